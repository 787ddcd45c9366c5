#include "algo/mesh/geodesic_distance.h"

#include <algorithm>
#include <cmath>
#include <functional>

#include "algo/core/assert.h"

namespace fm {

const char* geodesic_method_name(GeodesicMethod m) noexcept {
  return m == GeodesicMethod::kExact ? "exact" : "dijkstra";
}

double unfolded_point_source_distance(const Vec3& x1, const Vec3& x2, const Vec3& x3, double d1, double d2) {
  // 2-D frame: x1 = (0, 0), x2 = (len, 0), x3 = (u, w) with w > 0; the source s has s_y < 0.
  const Vec3 e = x2 - x1;
  const double len = e.norm();
  if (len <= 0.0) return GeodesicSolver::kInfinity;
  const Vec3 ex = e / len;
  const Vec3 r3 = x3 - x1;
  const double u = r3.dot(ex);
  const double w = (r3 - u * ex).norm();
  const double sx = (d1 * d1 - d2 * d2 + len * len) / (2.0 * len);
  const double sy2 = d1 * d1 - sx * sx;
  if (sy2 < 0.0 || w <= 0.0) return GeodesicSolver::kInfinity;
  const double sy = -std::sqrt(sy2);
  // Where the segment s -> x3 crosses the line of edge x1x2; it must hit the edge itself.
  const double t = -sy / (w - sy);
  const double cross_x = sx + t * (u - sx);
  if (cross_x < 0.0 || cross_x > len) return GeodesicSolver::kInfinity;
  return std::hypot(u - sx, w - sy);
}

GeodesicSolver::GeodesicSolver(const TriMesh& mesh, const MeshTopology& topo) : mesh_(mesh), topo_(topo) {}

void GeodesicSolver::offer(VertexId v, double d, std::vector<double>& dist) {
  // A settled vertex is re-opened when a clearly shorter path reaches it later: across an
  // obtuse triangle the straight line from the source comes through a corner that is farther
  // than the vertex itself, so it is settled before that line is known (label correcting).
  const double current = dist[ix(v)];
  if (!(d < current)) return;
  if (settled_[ix(v)]) {
    if (!(d < current - kReopenTolerance * current)) return;
    settled_[ix(v)] = 0;
  }
  dist[ix(v)] = d;
  heap_.push_back({d, v});
  std::push_heap(heap_.begin(), heap_.end(), std::greater<>{});
}

void GeodesicSolver::seed(const SurfacePoint& source, std::vector<double>& dist) {
  FM_ASSERT(source.face >= 0 && ix(source.face) < mesh_.num_faces(), "geodesic source face out of range");
  const std::size_t nv = mesh_.num_vertices();
  dist.assign(nv, kInfinity);
  settled_.assign(nv, 0);
  heap_.clear();
  const Vec3 p = surface_position(mesh_, source);
  for (VertexId v : mesh_.faces[ix(source.face)]) offer(v, (mesh_.vertices[ix(v)] - p).norm(), dist);
}

void GeodesicSolver::relax_from(VertexId v, GeodesicMethod method, std::vector<double>& dist) {
  const Vec3& pv = mesh_.vertices[ix(v)];
  for (VertexId n : topo_.vertex_neighbors(v)) offer(n, dist[ix(v)] + (mesh_.vertices[ix(n)] - pv).norm(), dist);
  if (method != GeodesicMethod::kExact) return;
  for (FaceId f : topo_.vertex_faces(v)) {
    const Face& face = mesh_.faces[ix(f)];
    std::size_t k = 0;
    while (face[k] != v) ++k;
    const VertexId a = face[(k + 1) % 3], b = face[(k + 2) % 3];
    const Vec3& pa = mesh_.vertices[ix(a)];
    const Vec3& pb = mesh_.vertices[ix(b)];
    if (settled_[ix(a)]) offer(b, unfolded_point_source_distance(pv, pa, pb, dist[ix(v)], dist[ix(a)]), dist);
    if (settled_[ix(b)]) offer(a, unfolded_point_source_distance(pv, pb, pa, dist[ix(v)], dist[ix(b)]), dist);
  }
}

void GeodesicSolver::march(double max_d, FaceId stop_face, GeodesicMethod method, std::vector<double>& dist) {
  while (!heap_.empty()) {
    std::pop_heap(heap_.begin(), heap_.end(), std::greater<>{});
    const HeapEntry top = heap_.back();
    heap_.pop_back();
    if (settled_[ix(top.v)] || top.d != dist[ix(top.v)]) continue;  // stale entry
    if (top.d > max_d) {
      offer(top.v, top.d, dist);  // keep it tentative; cleared below
      break;
    }
    settled_[ix(top.v)] = 1;
    relax_from(top.v, method, dist);
    if (stop_face >= 0) {
      // Once the target's corners are settled, only vertices nearer than them can still
      // shorten them (through a re-opening): march on up to the farthest corner, then stop.
      const Face& sf = mesh_.faces[ix(stop_face)];
      if (settled_[ix(sf[0])] && settled_[ix(sf[1])] && settled_[ix(sf[2])]) {
        max_d = std::min(max_d, std::max({dist[ix(sf[0])], dist[ix(sf[1])], dist[ix(sf[2])]}));
      }
    }
  }
  for (std::size_t v = 0; v < dist.size(); ++v) {
    if (!settled_[v]) dist[v] = kInfinity;
  }
}

void GeodesicSolver::distances_from(const SurfacePoint& source, double max_distance_m, GeodesicMethod method,
                                    std::vector<double>& dist) {
  seed(source, dist);
  march(max_distance_m, -1, method, dist);
}

double GeodesicSolver::distance_between(const SurfacePoint& source, const SurfacePoint& target,
                                        GeodesicMethod method, std::vector<double>& dist) {
  FM_ASSERT(target.face >= 0 && ix(target.face) < mesh_.num_faces(), "geodesic target face out of range");
  seed(source, dist);
  march(kInfinity, target.face, method, dist);
  if (source.face == target.face) {
    return (surface_position(mesh_, source) - surface_position(mesh_, target)).norm();
  }
  return distance_at(dist, target, method);
}

double GeodesicSolver::distance_at(const std::vector<double>& dist, const SurfacePoint& p,
                                   GeodesicMethod method) const {
  const Face& f = mesh_.faces[ix(p.face)];
  const Vec3 q = surface_position(mesh_, p);
  double best = kInfinity;
  for (std::size_t k = 0; k < 3; ++k) {
    const Vec3& pk = mesh_.vertices[ix(f[k])];
    best = std::min(best, dist[ix(f[k])] + (q - pk).norm());
    if (method != GeodesicMethod::kExact) continue;
    const std::size_t k1 = (k + 1) % 3;
    const Vec3& pk1 = mesh_.vertices[ix(f[k1])];
    if (std::isfinite(dist[ix(f[k])]) && std::isfinite(dist[ix(f[k1])]) && (q - pk).norm() > 0 &&
        (q - pk1).norm() > 0) {
      best = std::min(best, unfolded_point_source_distance(pk, pk1, q, dist[ix(f[k])], dist[ix(f[k1])]));
    }
  }
  return best;
}

}  // namespace fm
