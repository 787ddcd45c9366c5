#include "algo/mesh/geodesic_distance.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

#include <gtest/gtest.h>

#include "tests/support/geodesic_helpers.h"
#include "tests/support/shapes.h"

namespace fm {
namespace {

constexpr double kExactTolerance = 0.005;  // the bound for the accurate method: 0.5 %

struct ErrorStats {
  double max_rel = 0.0, mean_rel = 0.0;
  int n = 0;
};

// Relative error of `dist` against `truth(v)` over vertices with truth in [r_min, r_max].
template <typename Truth>
ErrorStats relative_errors(const TriMesh& m, const std::vector<double>& dist, Truth truth, double r_min,
                           double r_max) {
  ErrorStats s;
  for (std::size_t v = 0; v < m.num_vertices(); ++v) {
    const double t = truth(m.vertices[v]);
    if (t < r_min || t > r_max) continue;
    const double e = (dist[v] - t) / t;
    s.max_rel = std::max(s.max_rel, std::abs(e));
    s.mean_rel += e;
    ++s.n;
  }
  if (s.n > 0) s.mean_rel /= s.n;
  return s;
}

TEST(UnfoldedPointSource, ExactForAPointSourceInThePlane) {
  const Vec3 src(0.3, -2.0, 0.0), x1(0, 0, 0), x2(1, 0, 0), x3(0.4, 0.9, 0);
  const double d = unfolded_point_source_distance(x1, x2, x3, (x1 - src).norm(), (x2 - src).norm());
  EXPECT_NEAR(d, (x3 - src).norm(), 1e-12);
  // A ray from the source that misses the edge x1x2 is refused.
  const Vec3 far(5.0, -0.1, 0.0);
  EXPECT_TRUE(std::isinf(unfolded_point_source_distance(x1, x2, x3, (x1 - far).norm(), (x2 - far).norm())));
}

TEST(GeodesicDistance, PlaneExactMatchesEuclideanDijkstraOverestimates) {
  TriMesh m = test::make_plane_disk(0.06, 0.001);
  test::jitter_vertices(m, 0.0002, 7u);
  const MeshTopology topo(m);
  GeodesicSolver solver(m, topo);
  const VertexId c = test::nearest_vertex(m, Vec3::Zero());
  const Vec3 pc = m.vertices[ix(c)];
  auto truth = [&](const Vec3& x) { return (x - pc).norm(); };
  std::vector<double> exact, dijkstra;
  solver.distances_from(test::at_vertex(m, topo, c), 1.0, GeodesicMethod::kExact, exact);
  solver.distances_from(test::at_vertex(m, topo, c), 1.0, GeodesicMethod::kDijkstra, dijkstra);
  const ErrorStats e = relative_errors(m, exact, truth, 0.005, 0.055);
  const ErrorStats d = relative_errors(m, dijkstra, truth, 0.005, 0.055);
  std::printf("plane, 1 mm jittered: exact max %.4f%% mean %.4f%%; dijkstra max %.2f%% mean %.2f%%\n",
              100 * e.max_rel, 100 * e.mean_rel, 100 * d.max_rel, 100 * d.mean_rel);
  EXPECT_LT(e.max_rel, kExactTolerance);
  // Dijkstra never beats the straight line, and on average it is clearly longer: the paper's
  // over-estimate, kept for comparison, not a bug.
  for (std::size_t v = 0; v < m.num_vertices(); ++v) EXPECT_GE(dijkstra[v], truth(m.vertices[v]) - 1e-12);
  EXPECT_GT(d.mean_rel, 0.01);
}

TEST(GeodesicDistance, SphereGreatCircleWithinHalfPercent) {
  const double R = 0.08;
  const TriMesh m = test::make_sphere_with_edge(R, 0.001);
  const MeshTopology topo(m);
  GeodesicSolver solver(m, topo);
  const VertexId pole = test::nearest_vertex(m, Vec3(0, 0, R));
  const Vec3 n = m.vertices[ix(pole)].normalized();
  auto truth = [&](const Vec3& x) { return R * std::acos(std::clamp(n.dot(x.normalized()), -1.0, 1.0)); };
  std::vector<double> dist;
  solver.distances_from(test::at_vertex(m, topo, pole), 10.0, GeodesicMethod::kExact, dist);
  const ErrorStats e = relative_errors(m, dist, truth, 0.005, 0.9 * std::numbers::pi * R);
  std::printf("sphere R=80 mm, 1 mm edges: exact max %.4f%% mean %.4f%% over %d vertices\n", 100 * e.max_rel,
              100 * e.mean_rel, e.n);
  EXPECT_LT(e.max_rel, kExactTolerance);
}

TEST(GeodesicDistance, CylinderIsDevelopable) {
  const double R = 0.05;
  const TriMesh m = test::make_open_cylinder(R, 0.16, 0.001);
  const MeshTopology topo(m);
  GeodesicSolver solver(m, topo);
  const VertexId s = test::nearest_vertex(m, Vec3(0, 0, R));
  const Vec3 ps = m.vertices[ix(s)];
  auto truth = [&](const Vec3& x) {
    const double phi = std::atan2(x.x(), x.z()) - std::atan2(ps.x(), ps.z());
    return std::hypot(R * phi, x.y() - ps.y());
  };
  std::vector<double> dist;
  solver.distances_from(test::at_vertex(m, topo, s), 10.0, GeodesicMethod::kExact, dist);
  // Stay away from the back (|phi| near pi, where two fronts meet) and from the cut ends.
  const ErrorStats e = relative_errors(m, dist, truth, 0.005, 0.07);
  std::printf("cylinder R=50 mm, 1 mm edges: exact max %.4f%% mean %.4f%%\n", 100 * e.max_rel, 100 * e.mean_rel);
  EXPECT_LT(e.max_rel, kExactTolerance);
}

TEST(GeodesicDistance, SymmetricAndConsistentWithField) {
  const TriMesh m = test::make_sphere_with_edge(0.05, 0.002);
  const MeshTopology topo(m);
  GeodesicSolver solver(m, topo);
  const SurfacePoint a{10, Vec3(0.2, 0.3, 0.5)};
  const SurfacePoint b{static_cast<FaceId>(m.num_faces() / 2), Vec3(0.6, 0.1, 0.3)};
  std::vector<double> field, field_b;
  std::vector<VertexId> path;
  for (const GeodesicMethod method : {GeodesicMethod::kExact, GeodesicMethod::kDijkstra}) {
    SCOPED_TRACE(geodesic_method_name(method));
    const double ab = solver.distance_between(a, b, method, field, field_b, path);
    ASSERT_FALSE(path.empty());
    // The edge path starts at a's face and ends at b's face, through neighbouring vertices.
    const Face& fa = m.faces[ix(a.face)];
    const Face& fb = m.faces[ix(b.face)];
    EXPECT_TRUE(std::find(fa.begin(), fa.end(), path.front()) != fa.end());
    EXPECT_TRUE(std::find(fb.begin(), fb.end(), path.back()) != fb.end());
    for (std::size_t i = 1; i < path.size(); ++i) EXPECT_GE(topo.find_edge(path[i - 1], path[i]), 0);
    const double ba = solver.distance_between(b, a, method, field, field_b, path);
    // The exact method is one-sided, so a->b and b->a differ by its discretisation error; the
    // Dijkstra graph metric is symmetric to rounding.
    EXPECT_NEAR(ab, ba, (method == GeodesicMethod::kExact ? kExactTolerance : 1e-12) * ab);
    // The full field from a, read at b, gives the same answer as the early-stopped front.
    solver.distances_from(a, 10.0, method, field);
    EXPECT_NEAR(solver.distance_at(field, b, method), ab, 1e-12 * ab);
  }
}

TEST(GeodesicDistance, StopsAtMaxDistance) {
  const TriMesh m = test::make_plane_disk(0.05, 0.002);
  const MeshTopology topo(m);
  GeodesicSolver solver(m, topo);
  std::vector<double> dist;
  const VertexId c = test::nearest_vertex(m, Vec3::Zero());
  solver.distances_from(test::at_vertex(m, topo, c), 0.02, GeodesicMethod::kExact, dist);
  for (std::size_t v = 0; v < m.num_vertices(); ++v) {
    const double r = (m.vertices[v] - m.vertices[ix(c)]).norm();
    if (r < 0.019) {
      EXPECT_TRUE(std::isfinite(dist[v]));
    } else if (r > 0.021) {
      EXPECT_TRUE(std::isinf(dist[v]));
    }
  }
}

}  // namespace
}  // namespace fm
