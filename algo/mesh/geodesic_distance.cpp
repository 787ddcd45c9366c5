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

void GeodesicSolver::offer(Front& front, VertexId v, double d) {
  // A settled vertex is re-opened when a clearly shorter path reaches it later: across an
  // obtuse triangle the straight line from the source comes through a corner that is farther
  // than the vertex itself, so it is settled before that line is known (label correcting).
  std::vector<double>& dist = *front.dist;
  const double current = dist[ix(v)];
  if (!(d < current)) return;
  if (front.settled[ix(v)]) {
    if (!(d < current - kReopenTolerance * current)) return;
    front.settled[ix(v)] = 0;
  }
  dist[ix(v)] = d;
  front.heap.push_back({d, v});
  std::push_heap(front.heap.begin(), front.heap.end(), std::greater<>{});
}

void GeodesicSolver::seed(const SurfacePoint& source, Front& front) {
  FM_ASSERT(source.face >= 0 && ix(source.face) < mesh_.num_faces(), "geodesic source face out of range");
  const std::size_t nv = mesh_.num_vertices();
  front.dist->assign(nv, kInfinity);
  front.settled.assign(nv, 0);
  front.heap.clear();
  const Vec3 p = surface_position(mesh_, source);
  for (VertexId v : mesh_.faces[ix(source.face)]) offer(front, v, (mesh_.vertices[ix(v)] - p).norm());
}

void GeodesicSolver::drop_stale(Front& front) {
  while (!front.heap.empty()) {
    const HeapEntry& top = front.heap.front();
    if (!front.settled[ix(top.v)] && top.d == (*front.dist)[ix(top.v)]) return;
    std::pop_heap(front.heap.begin(), front.heap.end(), std::greater<>{});
    front.heap.pop_back();
  }
}

VertexId GeodesicSolver::settle_next(Front& front, GeodesicMethod method) {
  drop_stale(front);
  if (front.heap.empty()) return -1;
  std::pop_heap(front.heap.begin(), front.heap.end(), std::greater<>{});
  const VertexId v = front.heap.back().v;
  front.heap.pop_back();
  front.settled[ix(v)] = 1;
  relax_from(front, v, method);
  return v;
}

void GeodesicSolver::relax_from(Front& front, VertexId v, GeodesicMethod method) {
  const std::vector<double>& dist = *front.dist;
  const Vec3& pv = mesh_.vertices[ix(v)];
  for (VertexId n : topo_.vertex_neighbors(v)) offer(front, n, dist[ix(v)] + (mesh_.vertices[ix(n)] - pv).norm());
  if (method != GeodesicMethod::kExact) return;
  for (FaceId f : topo_.vertex_faces(v)) {
    const Face& face = mesh_.faces[ix(f)];
    std::size_t k = 0;
    while (face[k] != v) ++k;
    const VertexId a = face[(k + 1) % 3], b = face[(k + 2) % 3];
    const Vec3& pa = mesh_.vertices[ix(a)];
    const Vec3& pb = mesh_.vertices[ix(b)];
    if (front.settled[ix(a)]) offer(front, b, unfolded_point_source_distance(pv, pa, pb, dist[ix(v)], dist[ix(a)]));
    if (front.settled[ix(b)]) offer(front, a, unfolded_point_source_distance(pv, pb, pa, dist[ix(v)], dist[ix(b)]));
  }
}

void GeodesicSolver::clear_unsettled(Front& front) {
  std::vector<double>& dist = *front.dist;
  for (std::size_t v = 0; v < dist.size(); ++v) {
    if (!front.settled[v]) dist[v] = kInfinity;
  }
}

void GeodesicSolver::distances_from(const SurfacePoint& source, double max_distance_m, GeodesicMethod method,
                                    std::vector<double>& dist) {
  front_a_.dist = &dist;
  seed(source, front_a_);
  for (;;) {
    drop_stale(front_a_);
    if (front_a_.top() > max_distance_m || settle_next(front_a_, method) < 0) break;
  }
  clear_unsettled(front_a_);
}

void GeodesicSolver::descend(const std::vector<double>& field, VertexId v, std::vector<VertexId>& path) const {
  for (;;) {
    path.push_back(v);
    VertexId next = v;
    for (VertexId w : topo_.vertex_neighbors(v)) {
      if (field[ix(w)] < field[ix(next)]) next = w;
    }
    if (next == v) return;
    v = next;
  }
}

double GeodesicSolver::one_sided_distance(const SurfacePoint& a, const SurfacePoint& b, GeodesicMethod method,
                                          std::vector<double>& field_a, std::vector<VertexId>& path) {
  front_a_.dist = &field_a;
  seed(a, front_a_);
  const Face& target = mesh_.faces[ix(b.face)];
  double limit = kInfinity;
  for (;;) {
    drop_stale(front_a_);
    if (front_a_.top() > limit || settle_next(front_a_, method) < 0) break;
    // Once the target's corners are settled only nearer vertices can still shorten them
    // (through a re-opening): march on up to the farthest corner, then stop.
    if (limit == kInfinity && front_a_.settled[ix(target[0])] && front_a_.settled[ix(target[1])] &&
        front_a_.settled[ix(target[2])]) {
      limit = std::max({field_a[ix(target[0])], field_a[ix(target[1])], field_a[ix(target[2])]});
    }
  }
  clear_unsettled(front_a_);
  const Vec3 pb = surface_position(mesh_, b);
  VertexId corner = target[0];
  for (VertexId v : target) {
    if (field_a[ix(v)] + (mesh_.vertices[ix(v)] - pb).norm() <
        field_a[ix(corner)] + (mesh_.vertices[ix(corner)] - pb).norm()) {
      corner = v;
    }
  }
  descend(field_a, corner, path);
  std::reverse(path.begin(), path.end());
  return distance_at(field_a, b, method);
}

double GeodesicSolver::two_sided_distance(const SurfacePoint& a, const SurfacePoint& b, GeodesicMethod method,
                                          std::vector<double>& field_a, std::vector<double>& field_b,
                                          std::vector<VertexId>& path) {
  front_a_.dist = &field_a;
  front_b_.dist = &field_b;
  seed(a, front_a_);
  seed(b, front_b_);
  double best = kInfinity;
  VertexId meet = -1;
  for (;;) {
    drop_stale(front_a_);
    drop_stale(front_b_);
    // Bidirectional stop: no path through an unsettled vertex can beat `best` any more.
    if (front_a_.top() + front_b_.top() >= best) break;
    const bool grow_a = front_a_.top() <= front_b_.top();
    Front& grown = grow_a ? front_a_ : front_b_;
    const Front& other = grow_a ? front_b_ : front_a_;
    const VertexId v = settle_next(grown, method);
    if (v < 0) break;
    if (other.settled[ix(v)] && field_a[ix(v)] + field_b[ix(v)] < best) {
      best = field_a[ix(v)] + field_b[ix(v)];
      meet = v;
    }
  }
  clear_unsettled(front_a_);
  clear_unsettled(front_b_);
  if (meet < 0) return kInfinity;
  descend(field_a, meet, path);
  std::reverse(path.begin(), path.end());
  path.pop_back();  // meet is the first vertex of the other half
  descend(field_b, meet, path);
  return best;
}

double GeodesicSolver::distance_between(const SurfacePoint& a, const SurfacePoint& b, GeodesicMethod method,
                                        std::vector<double>& field_a, std::vector<double>& field_b,
                                        std::vector<VertexId>& path) {
  FM_ASSERT(b.face >= 0 && ix(b.face) < mesh_.num_faces(), "geodesic target face out of range");
  path.clear();
  if (a.face == b.face) {
    for (VertexId v : mesh_.faces[ix(a.face)]) path.push_back(v);
    return (surface_position(mesh_, a) - surface_position(mesh_, b)).norm();
  }
  return method == GeodesicMethod::kDijkstra ? two_sided_distance(a, b, method, field_a, field_b, path)
                                             : one_sided_distance(a, b, method, field_a, path);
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
