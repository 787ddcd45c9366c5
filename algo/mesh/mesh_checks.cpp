#include "algo/mesh/mesh_checks.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>

namespace fm {
namespace {

// True when face f traverses the edge as a -> b.
bool traverses(const Face& f, VertexId a, VertexId b) {
  for (std::size_t k = 0; k < 3; ++k) {
    if (f[k] == a && f[(k + 1) % 3] == b) return true;
  }
  return false;
}

std::int64_t count_inconsistent_edges(const TriMesh& mesh, const MeshTopology& topo) {
  std::int64_t n = 0;
  for (const Edge& e : topo.edges()) {
    if (e.face_count != 2) continue;
    const bool a = traverses(mesh.faces[ix(e.f0)], e.v0, e.v1);
    const bool b = traverses(mesh.faces[ix(e.f1)], e.v0, e.v1);
    if (a == b) ++n;
  }
  return n;
}

// A vertex is manifold when its faces form one fan: faces joined through edges at the vertex.
std::int64_t count_non_manifold_vertices(const TriMesh& mesh, const MeshTopology& topo) {
  std::int64_t n = 0;
  std::vector<std::int32_t> parent;
  for (std::size_t v = 0; v < mesh.num_vertices(); ++v) {
    const auto faces = topo.vertex_faces(static_cast<VertexId>(v));
    if (faces.size() < 2) continue;
    parent.resize(faces.size());
    std::iota(parent.begin(), parent.end(), 0);
    auto root = [&](std::int32_t x) {
      while (parent[ix(x)] != x) x = parent[ix(x)];
      return x;
    };
    for (std::size_t i = 0; i < faces.size(); ++i) {
      for (EdgeId eid : topo.face_edges(faces[i])) {
        const Edge& e = topo.edges()[ix(eid)];
        if ((e.v0 != static_cast<VertexId>(v) && e.v1 != static_cast<VertexId>(v)) || e.f1 < 0) continue;
        const FaceId other = e.f0 == faces[i] ? e.f1 : e.f0;
        const auto it = std::lower_bound(faces.begin(), faces.end(), other);
        if (it == faces.end() || *it != other) continue;
        const std::int32_t a = root(static_cast<std::int32_t>(i));
        const std::int32_t b = root(static_cast<std::int32_t>(it - faces.begin()));
        if (a != b) parent[ix(std::max(a, b))] = std::min(a, b);
      }
    }
    std::int32_t fans = 0;
    for (std::size_t i = 0; i < faces.size(); ++i) fans += root(static_cast<std::int32_t>(i)) == static_cast<std::int32_t>(i);
    if (fans > 1) ++n;
  }
  return n;
}

std::int64_t count_duplicate_vertices(const TriMesh& mesh) {
  std::vector<std::int32_t> order(mesh.num_vertices());
  std::iota(order.begin(), order.end(), 0);
  auto key = [&](std::int32_t i) {
    const Vec3& p = mesh.vertices[ix(i)];
    return std::tuple{p.x(), p.y(), p.z()};
  };
  std::sort(order.begin(), order.end(), [&](std::int32_t a, std::int32_t b) { return key(a) < key(b); });
  std::int64_t n = 0;
  for (std::size_t i = 1; i < order.size(); ++i) n += key(order[i]) == key(order[i - 1]);
  return n;
}

std::int64_t count_duplicate_faces(const TriMesh& mesh) {
  std::vector<Face> sorted(mesh.faces);
  for (Face& f : sorted) std::sort(f.begin(), f.end());
  std::sort(sorted.begin(), sorted.end());
  std::int64_t n = 0;
  for (std::size_t i = 1; i < sorted.size(); ++i) n += sorted[i] == sorted[i - 1];
  return n;
}

}  // namespace

Status validate_mesh_indices(const TriMesh& mesh) {
  for (std::size_t v = 0; v < mesh.num_vertices(); ++v) {
    if (!mesh.vertices[v].allFinite()) {
      return make_error(ErrorCode::kInvalidArgument, "mesh: vertex " + std::to_string(v) + " is not finite");
    }
  }
  for (std::size_t f = 0; f < mesh.num_faces(); ++f) {
    for (VertexId v : mesh.faces[f]) {
      if (v < 0 || ix(v) >= mesh.num_vertices()) {
        return make_error(ErrorCode::kInvalidArgument, "mesh: face " + std::to_string(f) + " references vertex " +
                                                           std::to_string(v) + " of " +
                                                           std::to_string(mesh.num_vertices()));
      }
    }
  }
  return {};
}

MeshReport check_mesh(const TriMesh& mesh, const MeshTopology& topo) {
  MeshReport r;
  r.num_vertices = static_cast<std::int64_t>(mesh.num_vertices());
  r.num_faces = static_cast<std::int64_t>(mesh.num_faces());
  r.num_edges = static_cast<std::int64_t>(topo.edges().size());
  for (const Edge& e : topo.edges()) r.non_manifold_edges += e.face_count > 2;
  r.non_manifold_vertices = count_non_manifold_vertices(mesh, topo);
  r.inconsistent_orientation_edges = count_inconsistent_edges(mesh, topo);
  r.duplicate_vertices = count_duplicate_vertices(mesh);
  r.duplicate_faces = count_duplicate_faces(mesh);
  const double mean_edge = mean_edge_length(mesh);
  const double min_area = 1e-12 * mean_edge * mean_edge;
  std::vector<std::uint8_t> referenced(mesh.num_vertices(), 0);
  for (std::size_t f = 0; f < mesh.num_faces(); ++f) {
    const Face& face = mesh.faces[f];
    for (VertexId v : face) referenced[ix(v)] = 1;
    const bool repeated = face[0] == face[1] || face[1] == face[2] || face[0] == face[2];
    r.degenerate_faces += repeated || face_area(mesh, static_cast<FaceId>(f)) <= min_area;
  }
  r.unreferenced_vertices = std::count(referenced.begin(), referenced.end(), std::uint8_t{0});
  r.boundary_loops = static_cast<std::int64_t>(topo.boundary_loops().size());
  r.components = topo.num_components();
  return r;
}

std::string MeshReport::summary() const {
  std::ostringstream s;
  s << num_vertices << " vertices, " << num_faces << " faces, " << components << " component(s), " << boundary_loops
    << " boundary loop(s), " << non_manifold_edges << " non-manifold edges, " << non_manifold_vertices
    << " non-manifold vertices, " << inconsistent_orientation_edges << " flipped edges, " << duplicate_vertices
    << " duplicate vertices, " << duplicate_faces << " duplicate faces, " << degenerate_faces
    << " degenerate faces, " << unreferenced_vertices << " unreferenced vertices";
  return s.str();
}

}  // namespace fm
