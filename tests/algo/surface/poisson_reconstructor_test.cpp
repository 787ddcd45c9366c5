#include "algo/surface/poisson_reconstructor.h"

#include <cmath>
#include <cstdio>
#include <numbers>
#include <vector>

#include <gtest/gtest.h>

#include "algo/mesh/mesh_checks.h"
#include "algo/mesh/mesh_topology.h"

namespace fm {
namespace {

constexpr double kRadius = 0.08;

// Fibonacci sphere: n nearly uniform points, outward normals.
void sphere_samples(std::size_t n, std::vector<Vec3>& pts, std::vector<Vec3>& nrm, double radius = kRadius) {
  const double golden = std::numbers::pi * (3.0 - std::sqrt(5.0));
  for (std::size_t i = 0; i < n; ++i) {
    const double z = 1.0 - 2.0 * (static_cast<double>(i) + 0.5) / static_cast<double>(n);
    const double r = std::sqrt(1.0 - z * z), phi = golden * static_cast<double>(i);
    const Vec3 u(r * std::cos(phi), r * std::sin(phi), z);
    pts.push_back(radius * u + Vec3(0.01, -0.02, 0.5));
    nrm.push_back(u);
  }
}

PoissonConfig coarse_config() {
  PoissonConfig cfg;
  cfg.max_resolution = 64;
  cfg.levels = 4;
  cfg.max_points = 20000;
  return cfg;
}

TEST(PoissonReconstructor, SphereWithinGridTolerance) {
  std::vector<Vec3> pts, nrm;
  sphere_samples(20000, pts, nrm);
  PoissonReconstructor rec(coarse_config());
  TriMesh mesh;
  auto stats = rec.reconstruct(pts, nrm, {}, mesh);
  ASSERT_TRUE(stats.ok()) << stats.error().message;
  const double h = stats->cell_m;
  double sum = 0.0, worst = 0.0;
  for (const Vec3& v : mesh.vertices) {
    const double d = std::abs((v - Vec3(0.01, -0.02, 0.5)).norm() - kRadius);
    sum += d;
    worst = std::max(worst, d);
  }
  const double mean = sum / static_cast<double>(mesh.num_vertices());
  const double area_err = total_area(mesh) / (4.0 * std::numbers::pi * kRadius * kRadius) - 1.0;
  std::printf("h = %.2f mm, %zu V, mean %.3f mm, max %.3f mm, area err %.3f %%, iso %.4f, it %d/%d/%d/%d res %.1e\n",
              h * 1e3, mesh.num_vertices(), mean * 1e3, worst * 1e3, area_err * 100, static_cast<double>(stats->iso),
              stats->cg_iterations[0], stats->cg_iterations[1], stats->cg_iterations[2], stats->cg_iterations[3],
              stats->relative_residual);
  const MeshTopology topo(mesh);
  const MeshReport rep = check_mesh(mesh, topo);
  EXPECT_TRUE(rep.is_manifold()) << rep.summary();
  EXPECT_EQ(rep.boundary_loops, 0) << rep.summary();
  EXPECT_EQ(rep.components, 1);
  EXPECT_EQ(rep.duplicate_vertices, 0);
  EXPECT_EQ(rep.inconsistent_orientation_edges, 0);
  EXPECT_EQ(rep.degenerate_faces, 0);
  EXPECT_LT(mean, 1e-3);
  EXPECT_LT(worst, 1e-3);
  EXPECT_LT(std::abs(area_err), 0.02);
}

// With cell_m the finest cell is the same for boxes of any size that fit max_resolution cells of
// it (a scan that covers more keeps its detail); a box that does not gets max_resolution cells.
TEST(PoissonReconstructor, AFixedCellDoesNotFollowTheBox) {
  PoissonConfig fixed = coarse_config();
  fixed.cell_m = 0.004;
  auto cell = [](const PoissonConfig& cfg, double radius) {
    std::vector<Vec3> pts, nrm;
    sphere_samples(8000, pts, nrm, radius);
    PoissonReconstructor rec(cfg);
    TriMesh mesh;
    auto stats = rec.reconstruct(pts, nrm, {}, mesh);
    EXPECT_TRUE(stats.ok()) << stats.error().message;
    return stats.ok() ? stats->cell_m : 0.0;
  };
  // Padded side = 2 r (1 + 2 x 0.08): 64 cells of it are 2.9 mm (r 80 mm) and 2.2 mm (r 60 mm).
  const double side80 = 2 * 0.08 * (1 + 2 * coarse_config().padding), side60 = 2 * 0.06 * (1 + 2 * coarse_config().padding);
  EXPECT_NEAR(cell(coarse_config(), 0.08), side80 / 64, 1e-4);
  EXPECT_NEAR(cell(coarse_config(), 0.06), side60 / 64, 1e-4);
  EXPECT_EQ(cell(fixed, 0.08), 0.004);
  EXPECT_EQ(cell(fixed, 0.06), 0.004);
  // r 150 mm: 348 mm padded, more than 64 cells of 4 mm: 64 cells of 5.4 mm.
  const double side150 = 2 * 0.15 * (1 + 2 * coarse_config().padding);
  EXPECT_NEAR(cell(fixed, 0.15), side150 / 64, 1e-4);
}

}  // namespace
}  // namespace fm
