#include "algo/surface/smooth_mesh.h"

#include <vector>

#include "algo/mesh/mesh_topology.h"

namespace fm {
namespace {

void umbrella_step(TriMesh& mesh, const MeshTopology& topo, double factor, std::vector<Vec3>& next) {
  for (std::size_t v = 0; v < mesh.num_vertices(); ++v) {
    const auto vid = static_cast<VertexId>(v);
    const auto nb = topo.vertex_neighbors(vid);
    if (topo.is_boundary_vertex(vid) || nb.empty()) {
      next[v] = mesh.vertices[v];
      continue;
    }
    Vec3 mean = Vec3::Zero();
    for (VertexId u : nb) mean += mesh.vertices[ix(u)];
    mean /= static_cast<double>(nb.size());
    next[v] = mesh.vertices[v] + factor * (mean - mesh.vertices[v]);
  }
  mesh.vertices.swap(next);
}

}  // namespace

void smooth_taubin(TriMesh& mesh, const SmoothParams& params) {
  if (mesh.num_vertices() == 0 || params.iterations <= 0) return;
  smooth_taubin(mesh, MeshTopology(mesh), params);
}

void smooth_taubin(TriMesh& mesh, const MeshTopology& topo, const SmoothParams& params) {
  if (mesh.num_vertices() == 0 || params.iterations <= 0) return;
  std::vector<Vec3> next(mesh.num_vertices());
  for (std::int32_t it = 0; it < params.iterations; ++it) {
    umbrella_step(mesh, topo, params.lambda, next);
    umbrella_step(mesh, topo, params.mu, next);
  }
}

}  // namespace fm
