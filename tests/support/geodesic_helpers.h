// Small helpers for tests that start geodesics at vertices.
#pragma once

#include "algo/mesh/mesh_topology.h"

namespace fm::test {

// The surface point at vertex v (first incident face, one-hot barycentric weights).
inline SurfacePoint at_vertex(const TriMesh& mesh, const MeshTopology& topo, VertexId v) {
  const FaceId f = topo.vertex_faces(v)[0];
  SurfacePoint p{f, Vec3::Zero()};
  for (int k = 0; k < 3; ++k) {
    if (mesh.faces[ix(f)][static_cast<std::size_t>(k)] == v) p.bary[k] = 1.0;
  }
  return p;
}

// The vertex nearest to x (brute force).
inline VertexId nearest_vertex(const TriMesh& mesh, const Vec3& x) {
  VertexId best = 0;
  for (std::size_t v = 1; v < mesh.num_vertices(); ++v) {
    if ((mesh.vertices[v] - x).squaredNorm() < (mesh.vertices[ix(best)] - x).squaredNorm()) {
      best = static_cast<VertexId>(v);
    }
  }
  return best;
}

}  // namespace fm::test
