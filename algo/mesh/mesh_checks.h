// Validity report of a triangle mesh: the paper needs a manifold mesh with exactly
// one boundary loop, no holes, no duplicates, one connected component.
#pragma once

#include <string>

#include "algo/core/result.h"
#include "algo/mesh/mesh_topology.h"

namespace fm {

struct MeshReport {
  std::int64_t num_vertices = 0, num_faces = 0, num_edges = 0;
  std::int64_t non_manifold_edges = 0;      // edges with more than two faces
  std::int64_t non_manifold_vertices = 0;   // faces around the vertex form more than one fan
  std::int64_t inconsistent_orientation_edges = 0;  // both faces traverse the edge the same way
  std::int64_t duplicate_vertices = 0;      // exact same coordinates as an earlier vertex
  std::int64_t duplicate_faces = 0;         // same vertex set as an earlier face
  std::int64_t degenerate_faces = 0;        // repeated index or area < 1e-12 * mean edge^2
  std::int64_t unreferenced_vertices = 0;
  std::int64_t boundary_loops = 0;
  std::int64_t components = 0;

  bool is_manifold() const noexcept { return non_manifold_edges == 0 && non_manifold_vertices == 0; }
  // The paper's requirement on a face scan (section 3.1).
  bool is_clean_face_mesh() const noexcept {
    return is_manifold() && inconsistent_orientation_edges == 0 && duplicate_vertices == 0 &&
           duplicate_faces == 0 && degenerate_faces == 0 && boundary_loops == 1 && components == 1;
  }
  std::string summary() const;  // one line
};

MeshReport check_mesh(const TriMesh& mesh, const MeshTopology& topo);

// Pre-check before building a topology: all indices in range, all coordinates finite.
Status validate_mesh_indices(const TriMesh& mesh);

}  // namespace fm
