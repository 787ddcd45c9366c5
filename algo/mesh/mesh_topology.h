// Edge and vertex adjacency of a TriMesh, built once (O(F log F), allocates),
// then queried many times. Deterministic: edges are sorted by (min, max) vertex.
#pragma once

#include <span>
#include <vector>

#include "algo/mesh/tri_mesh.h"

namespace fm {

using EdgeId = std::int32_t;

struct Edge {
  VertexId v0, v1;           // v0 < v1
  FaceId f0 = -1, f1 = -1;   // incident faces; f1 = -1 on the boundary
  std::int32_t face_count = 0;  // > 2 means non-manifold
};

class MeshTopology {
 public:
  // Pre: every face index is in [0, #V). Degenerate faces (repeated index) are skipped.
  explicit MeshTopology(const TriMesh& mesh);

  std::span<const Edge> edges() const noexcept { return edges_; }
  // Edge ids of face f, edge k joins corner k and corner (k+1)%3.
  const std::array<EdgeId, 3>& face_edges(FaceId f) const { return face_edges_[static_cast<std::size_t>(f)]; }
  std::span<const VertexId> vertex_neighbors(VertexId v) const;   // sorted ascending
  std::span<const FaceId> vertex_faces(VertexId v) const;         // sorted ascending
  EdgeId find_edge(VertexId a, VertexId b) const;                 // -1 if absent

  bool is_boundary_vertex(VertexId v) const { return boundary_vertex_[static_cast<std::size_t>(v)] != 0; }

  // Boundary loops as ordered vertex cycles (each loop starts at its smallest vertex id,
  // loops sorted by that id). Only meaningful on an edge-manifold mesh.
  const std::vector<std::vector<VertexId>>& boundary_loops() const noexcept { return loops_; }

  // Connected components over faces sharing an edge: component id per face (0..n-1,
  // numbered by smallest face id) and the count.
  const std::vector<std::int32_t>& face_component() const noexcept { return face_component_; }
  std::int32_t num_components() const noexcept { return num_components_; }

 private:
  std::vector<Edge> edges_;
  std::vector<std::array<EdgeId, 3>> face_edges_;
  std::vector<std::int32_t> vv_offsets_, vf_offsets_;
  std::vector<VertexId> vv_;
  std::vector<FaceId> vf_;
  std::vector<std::uint8_t> boundary_vertex_;
  std::vector<std::vector<VertexId>> loops_;
  std::vector<std::int32_t> face_component_;
  std::int32_t num_components_ = 0;
};

}  // namespace fm
