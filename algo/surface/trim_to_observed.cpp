#include "algo/surface/trim_to_observed.h"

#include <algorithm>
#include <numbers>
#include <optional>
#include <queue>
#include <utility>
#include <vector>

#include "algo/mesh/mesh_checks.h"
#include "algo/mesh/mesh_topology.h"
#include "algo/surface/point_grid.h"

namespace fm {
namespace {

using Mask = std::vector<std::uint8_t>;  // per face: 1 = kept (observed), 0 = not, 2 = another surface

// Per-vertex sample density (points per m^2), smoothed over mesh neighbours.
std::vector<double> vertex_density(const TriMesh& mesh, const MeshTopology& topo, const PointGrid& grid,
                                   const TrimParams& p) {
  const double disk = std::numbers::pi * p.density_radius_m * p.density_radius_m;
  std::vector<double> d(mesh.num_vertices()), tmp(mesh.num_vertices());
  for (std::size_t v = 0; v < d.size(); ++v) d[v] = grid.count_within(mesh.vertices[v], p.density_radius_m) / disk;
  for (std::int32_t it = 0; it < p.smoothing_iterations; ++it) {
    for (std::size_t v = 0; v < d.size(); ++v) {
      const auto nb = topo.vertex_neighbors(static_cast<VertexId>(v));
      double s = d[v];
      for (VertexId u : nb) s += d[ix(u)];
      tmp[v] = s / static_cast<double>(nb.size() + 1);
    }
    d.swap(tmp);
  }
  return d;
}

// Median density at (up to 4096 evenly strided) samples.
double median_sample_density(std::span<const Vec3> points, const PointGrid& grid, double radius_m) {
  const std::size_t stride = std::max<std::size_t>(1, points.size() / 4096);
  std::vector<double> c;
  for (std::size_t i = 0; i < points.size(); i += stride) c.push_back(grid.count_within(points[i], radius_m));
  std::nth_element(c.begin(), c.begin() + static_cast<std::ptrdiff_t>(c.size() / 2), c.end());
  return c[c.size() / 2] / (std::numbers::pi * radius_m * radius_m);
}

FaceId other_face(const Edge& e, FaceId f) { return e.f0 == f ? e.f1 : e.f0; }

// The clean-up's per-face buffers, reused by every round (a face list each: about 1.2 MB on a
// face's closed mesh, which the daemon would otherwise map and fault in afresh each time).
struct Scratch {
  std::vector<std::int32_t> label;
  std::vector<FaceId> stack;
  std::vector<double> area;
};

// Components of the faces with mask == value (over shared edges); fills the label per face
// (-1 elsewhere) and the area per label.
void components(const TriMesh& mesh, const MeshTopology& topo, const Mask& mask, std::uint8_t value, Scratch& s) {
  std::vector<std::int32_t>& label = s.label;
  std::vector<FaceId>& stack = s.stack;
  std::vector<double>& area = s.area;
  label.assign(mesh.num_faces(), -1);
  stack.clear();
  area.clear();
  for (std::size_t seed = 0; seed < mesh.num_faces(); ++seed) {
    if (mask[seed] != value || label[seed] >= 0) continue;
    const auto id = static_cast<std::int32_t>(area.size());
    area.push_back(0.0);
    label[seed] = id;
    stack.push_back(static_cast<FaceId>(seed));
    while (!stack.empty()) {
      const FaceId f = stack.back();
      stack.pop_back();
      area.back() += face_area(mesh, f);
      for (EdgeId e : topo.face_edges(f)) {
        const FaceId g = other_face(topo.edges()[ix(e)], f);
        if (g >= 0 && mask[ix(g)] == value && label[ix(g)] < 0) {
          label[ix(g)] = id;
          stack.push_back(g);
        }
      }
    }
  }
}

std::int32_t largest(const std::vector<double>& area) {
  std::int32_t best = -1;
  for (std::size_t i = 0; i < area.size(); ++i) {
    if (best < 0 || area[i] > area[ix(best)]) best = static_cast<std::int32_t>(i);
  }
  return best;
}

// Poisson may close more than one surface (a small bubble around stray samples inside the head):
// only the connected surface holding the largest observed area is the face. Every face of the
// other surfaces gets mask 2, which neither the islands nor the hole filling below touch, so an
// unobserved bubble is not mistaken for a hole to fill.
void exclude_minor_surfaces(const TriMesh& mesh, const MeshTopology& topo, Mask& mask, Scratch& s) {
  components(mesh, topo, Mask(mesh.num_faces(), 1), 1, s);
  const std::vector<std::int32_t>& surface = s.label;
  std::vector<double> observed(s.area.size(), 0.0);
  for (std::size_t f = 0; f < mask.size(); ++f) {
    if (mask[f] == 1) observed[ix(surface[f])] += face_area(mesh, static_cast<FaceId>(f));
  }
  const std::int32_t main = largest(observed);
  for (std::size_t f = 0; f < mask.size(); ++f) {
    if (surface[f] != main) mask[f] = 2;
  }
}

// Keeps only the largest component of faces with mask == value; the others get the other value.
bool keep_largest(const TriMesh& mesh, const MeshTopology& topo, Mask& mask, std::uint8_t value, Scratch& s) {
  components(mesh, topo, mask, value, s);
  const std::vector<std::int32_t>& label = s.label;
  const std::int32_t best = largest(s.area);
  bool changed = false;
  for (std::size_t f = 0; f < mask.size(); ++f) {
    if (label[f] >= 0 && label[f] != best) {
      mask[f] = static_cast<std::uint8_t>(1 - value);
      changed = true;
    }
  }
  return changed;
}

// Fans of kept faces around v (union-find over the faces of v joined across edges at v).
// Drops every fan but the one with most faces. Returns true if a face was dropped.
bool split_pinched_vertex(const MeshTopology& topo, VertexId v, Mask& mask) {
  const auto vf = topo.vertex_faces(v);
  std::vector<std::int32_t> root(vf.size());
  for (std::size_t i = 0; i < vf.size(); ++i) root[i] = static_cast<std::int32_t>(i);
  const auto find = [&](std::int32_t i) {
    while (root[ix(i)] != i) i = root[ix(i)];
    return i;
  };
  for (std::size_t i = 0; i < vf.size(); ++i) {
    if (mask[ix(vf[i])] != 1) continue;
    for (EdgeId e : topo.face_edges(vf[i])) {
      const Edge& edge = topo.edges()[ix(e)];
      if (edge.v0 != v && edge.v1 != v) continue;
      const FaceId g = other_face(edge, vf[i]);
      if (g < 0 || mask[ix(g)] != 1) continue;
      const auto j = static_cast<std::size_t>(std::lower_bound(vf.begin(), vf.end(), g) - vf.begin());
      root[ix(find(static_cast<std::int32_t>(i)))] = find(static_cast<std::int32_t>(j));
    }
  }
  std::vector<std::int32_t> size(vf.size(), 0);
  std::int32_t fans = 0;
  for (std::size_t i = 0; i < vf.size(); ++i) {
    if (mask[ix(vf[i])] == 1 && size[ix(find(static_cast<std::int32_t>(i)))]++ == 0) ++fans;
  }
  if (fans <= 1) return false;
  const auto best = static_cast<std::int32_t>(std::max_element(size.begin(), size.end()) - size.begin());
  for (std::size_t i = 0; i < vf.size(); ++i) {
    if (mask[ix(vf[i])] == 1 && find(static_cast<std::int32_t>(i)) != best) mask[ix(vf[i])] = 0;
  }
  return true;
}

bool split_pinched_vertices(const TriMesh& mesh, const MeshTopology& topo, Mask& mask) {
  bool changed = false;
  for (std::size_t v = 0; v < mesh.num_vertices(); ++v) {
    changed |= split_pinched_vertex(topo, static_cast<VertexId>(v), mask);
  }
  return changed;
}

// V - E + F of the kept faces: 1 for a disk (a connected manifold with one boundary loop and no
// handle), 2 - 2 * handles - loops in general.
std::int64_t kept_euler_characteristic(const TriMesh& mesh, const MeshTopology& topo, const Mask& mask) {
  std::vector<std::uint8_t> vertex_kept(mesh.num_vertices(), 0), edge_kept(topo.edges().size(), 0);
  std::int64_t v = 0, e = 0, f = 0;
  for (std::size_t i = 0; i < mask.size(); ++i) {
    if (mask[i] != 1) continue;
    ++f;
    for (VertexId c : mesh.faces[i]) {
      if (vertex_kept[ix(c)] == 0) vertex_kept[ix(c)] = 1, ++v;
    }
    for (EdgeId k : topo.face_edges(static_cast<FaceId>(i))) {
      if (edge_kept[ix(k)] == 0) edge_kept[ix(k)] = 1, ++e;
    }
  }
  return v - e + f;
}

// Poisson's surface can carry small handles where the samples thin out (seen at the side of the
// neck, at the edge of the observed region, on a 16-frame recording). The clean-up above assumes
// genus 0: on a handle it keeps a region with a handle, or with a second boundary loop (the mouth
// of a handle whose other end is unobserved: that "hole" belongs to the largest unobserved region,
// so it is not filled). In the second case (trim_to_observed) the kept region is grown again as a
// topological disk: from its
// densest face, the densest candidate first, a kept face joins when that keeps the region a disk,
// i.e. it shares two edges with the region, or one edge and its third corner is not in the region
// yet (a face refused is tried again when a neighbour joins). The faces left out are seams where
// the growing fronts meet around a handle (on that recording 30 faces within 1 cm, at the mouth).
void grow_disk(const TriMesh& mesh, const MeshTopology& topo, const std::vector<double>& face_density, Mask& mask) {
  FaceId seed = -1;
  for (std::size_t f = 0; f < mask.size(); ++f) {
    if (mask[f] == 1 && (seed < 0 || face_density[f] > face_density[ix(seed)])) seed = static_cast<FaceId>(f);
  }
  if (seed < 0) return;
  using Candidate = std::pair<double, FaceId>;  // densest first; equal densities: lowest face id first
  const auto later = [](const Candidate& a, const Candidate& b) {
    return a.first < b.first || (a.first == b.first && a.second > b.second);
  };
  std::priority_queue<Candidate, std::vector<Candidate>, decltype(later)> queue(later);
  std::vector<std::uint8_t> in_disk(mask.size(), 0);
  std::vector<std::int32_t> corner_use(mesh.num_vertices(), 0);  // disk faces at each vertex
  queue.emplace(face_density[ix(seed)], seed);
  while (!queue.empty()) {
    const FaceId f = queue.top().second;
    queue.pop();
    if (in_disk[ix(f)]) continue;
    const auto& fe = topo.face_edges(f);
    std::int32_t shared = 0, shared_edge = -1;
    for (std::int32_t k = 0; k < 3; ++k) {
      const FaceId g = other_face(topo.edges()[ix(fe[ix(k)])], f);
      if (g >= 0 && in_disk[ix(g)]) ++shared, shared_edge = k;
    }
    const Face& t = mesh.faces[ix(f)];
    if (f != seed) {
      if (shared == 0 || shared == 3) continue;
      if (shared == 1 && corner_use[ix(t[ix((shared_edge + 2) % 3)])] > 0) continue;  // would pinch or wrap
    }
    in_disk[ix(f)] = 1;
    for (VertexId c : t) ++corner_use[ix(c)];
    for (EdgeId e : fe) {  // a refused neighbour is tried again here: it may fit now
      const FaceId g = other_face(topo.edges()[ix(e)], f);
      if (g >= 0 && mask[ix(g)] == 1 && !in_disk[ix(g)]) queue.emplace(face_density[ix(g)], g);
    }
  }
  for (std::size_t f = 0; f < mask.size(); ++f) {
    if (mask[f] == 1 && !in_disk[f]) mask[f] = 0;
  }
}

TriMesh extract(const TriMesh& mesh, const Mask& mask) {
  std::vector<VertexId> remap(mesh.num_vertices(), -1);
  for (std::size_t f = 0; f < mesh.num_faces(); ++f) {
    if (mask[f] != 1) continue;
    for (VertexId v : mesh.faces[f]) remap[ix(v)] = 0;
  }
  TriMesh out;
  for (std::size_t v = 0; v < remap.size(); ++v) {
    if (remap[v] < 0) continue;
    remap[v] = static_cast<VertexId>(out.vertices.size());
    out.vertices.push_back(mesh.vertices[v]);
  }
  for (std::size_t f = 0; f < mesh.num_faces(); ++f) {
    if (mask[f] != 1) continue;
    const Face& t = mesh.faces[f];
    out.faces.push_back(Face{remap[ix(t[0])], remap[ix(t[1])], remap[ix(t[2])]});
  }
  return out;
}

}  // namespace

Result<TriMesh> trim_to_observed(const TriMesh& closed, std::span<const Vec3> points, const TrimParams& params) {
  std::optional<MeshTopology> topology;
  return trim_to_observed(closed, points, params, topology);
}

Result<TriMesh> trim_to_observed(const TriMesh& closed, std::span<const Vec3> points, const TrimParams& params,
                                 std::optional<MeshTopology>& topology) {
  topology.reset();
  if (closed.num_faces() == 0 || points.empty()) return make_error(ErrorCode::kInvalidArgument, "trim: empty mesh or points");
  if (!(params.density_radius_m > 0.0) || !(params.min_density_ratio > 0.0) || params.max_cleanup_rounds < 1) {
    return make_error(ErrorCode::kInvalidArgument, "trim: bad parameters");
  }
  if (Status s = validate_mesh_indices(closed); !s.ok()) return std::move(s).error();
  // The closed mesh's topology and per-face buffers are freed as soon as they are done with, so
  // that their peak and the trimmed mesh's topology's do not add up (the daemon's VmHWM).
  std::optional<MeshTopology> closed_topo(std::in_place, closed);
  const MeshTopology& topo = *closed_topo;
  Mask mask(closed.num_faces(), 0);
  std::vector<double> face_density(closed.num_faces());
  bool any = false;
  {
    PointGrid grid;
    grid.build(points, params.density_radius_m);
    const std::vector<double> density = vertex_density(closed, topo, grid, params);
    const double threshold = params.min_density_ratio * median_sample_density(points, grid, params.density_radius_m);
    for (std::size_t f = 0; f < closed.num_faces(); ++f) {
      const Face& t = closed.faces[f];
      const double d = (density[ix(t[0])] + density[ix(t[1])] + density[ix(t[2])]) / 3.0;
      face_density[f] = d;
      mask[f] = d >= threshold ? 1 : 0;
      any |= mask[f] != 0;
    }
  }
  if (!any) return make_error(ErrorCode::kNotFound, "trim: no face has enough samples nearby");
  bool converged = false;
  {
    Scratch scratch;
    exclude_minor_surfaces(closed, topo, mask, scratch);
    for (std::int32_t round = 0; round < params.max_cleanup_rounds && !converged; ++round) {
      keep_largest(closed, topo, mask, 1, scratch);  // islands go
      keep_largest(closed, topo, mask, 0, scratch);  // inner holes are filled
      converged = !split_pinched_vertices(closed, topo, mask);
    }
  }
  if (!converged) return make_error(ErrorCode::kNumerical, "trim: clean-up did not converge");
  // A disk (V - E + F = 1) is never grown again: the closed mesh's topology and the densities
  // are not needed past this point then (the usual case).
  const bool disk = kept_euler_characteristic(closed, topo, mask) == 1;
  TriMesh out = extract(closed, mask);
  if (disk) {
    closed_topo.reset();
    std::vector<double>().swap(face_density);
  }
  std::optional<MeshTopology>& out_topo = topology;
  out_topo.emplace(out);
  if (!disk && out_topo->boundary_loops().size() > 1) {
    // The mouth of a handle as a second loop: grown again as a disk. A handle with one loop (both
    // ends observed) is kept: the seam that cuts it can run through the face (on two foreign heads
    // it passed 2.4 and 14 mm from the nose tip) and leave nothing measurable.
    grow_disk(closed, topo, face_density, mask);
    out = extract(closed, mask);
    out_topo.emplace(out);
  }
  const MeshReport report = check_mesh(out, *out_topo);
  if (!report.is_clean_face_mesh()) {
    topology.reset();
    return make_error(ErrorCode::kNumerical, "trim: result is not a clean face mesh: " + report.summary());
  }
  return out;
}

}  // namespace fm
