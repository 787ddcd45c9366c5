#include "algo/features/geodesic_isoline.h"

#include <cmath>
#include <cstdio>
#include <numbers>

#include <gtest/gtest.h>

#include "algo/mesh/geodesic_distance.h"
#include "tests/support/geodesic_helpers.h"
#include "tests/support/shapes.h"

namespace fm {
namespace {


// A linear interpolant of |x| on triangles of size h sits at most h^2/(2r) from the cone, so the
// iso-line moves by that much and its length by the factor h^2/(2 r^2).
double interpolation_tolerance(double h, double r) { return h * h / (2 * r * r); }

TEST(GeodesicIsoline, LinearFieldOnPlaneGivesStraightSegments) {
  const TriMesh m = test::make_plane_grid(0.05, 0.003);
  std::vector<double> field(m.num_vertices());
  for (std::size_t v = 0; v < m.num_vertices(); ++v) field[v] = m.vertices[v].x();
  std::vector<double> levels{-0.02, 0.0, 0.0101}, lengths(3);
  isoline_lengths(m, field, levels, lengths);
  for (double L : lengths) EXPECT_NEAR(L, 0.1, 1e-9);  // a straight cut across the 10 cm square
}

TEST(GeodesicIsoline, GeodesicCirclesOnPlaneAndSphere) {
  const double h = 0.001;
  {
    TriMesh m = test::make_plane_disk(0.12, h);
    test::jitter_vertices(m, 0.0002, 11u);
    const MeshTopology topo(m);
    GeodesicSolver solver(m, topo);
    std::vector<double> dist;
    solver.distances_from(test::at_vertex(m, topo, test::nearest_vertex(m, Vec3::Zero())), 1.0,
                          GeodesicMethod::kExact, dist);
    std::vector<double> levels{0.02, 0.05, 0.1}, lengths(3);
    isoline_lengths(m, dist, levels, lengths);
    for (std::size_t i = 0; i < levels.size(); ++i) {
      const double truth = 2 * std::numbers::pi * levels[i];
      EXPECT_NEAR(lengths[i], truth, truth * (0.005 + interpolation_tolerance(1.4 * h, levels[i])));
    }
  }
  {
    const double R = 0.08;
    const TriMesh m = test::make_sphere_with_edge(R, h);
    const MeshTopology topo(m);
    GeodesicSolver solver(m, topo);
    std::vector<double> exact, dijkstra;
    const SurfacePoint pole = test::at_vertex(m, topo, test::nearest_vertex(m, Vec3(0, 0, R)));
    solver.distances_from(pole, 1.0, GeodesicMethod::kExact, exact);
    solver.distances_from(pole, 1.0, GeodesicMethod::kDijkstra, dijkstra);
    std::vector<double> levels{0.02, 0.06, 0.1}, le(3), ld(3);
    isoline_lengths(m, exact, levels, le);
    isoline_lengths(m, dijkstra, levels, ld);
    for (std::size_t i = 0; i < levels.size(); ++i) {
      const double truth = 2 * std::numbers::pi * R * std::sin(levels[i] / R);
      std::printf("sphere geodesic circle rho=%.0f mm: exact %+.3f%%, dijkstra %+.3f%%\n", levels[i] * 1e3,
                  100 * (le[i] / truth - 1), 100 * (ld[i] / truth - 1));
      EXPECT_NEAR(le[i], truth, truth * (0.005 + interpolation_tolerance(1.4 * h, levels[i])));
      // Dijkstra over-estimates distances, so its iso-line sits inside: shorter here.
      EXPECT_LT(ld[i], le[i]);
    }
  }
}

}  // namespace
}  // namespace fm
