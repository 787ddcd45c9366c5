#include "algo/surface/compare_surfaces.h"

#include <cstdio>
#include <numbers>
#include <random>

#include <gtest/gtest.h>

#include "algo/mesh/closest_point.h"
#include "algo/surface/triangle_grid.h"
#include "sim/head_generator.h"
#include "tests/algo/surface/surface_test_util.h"
#include "tests/support/shapes.h"

namespace fm {
namespace {

const sim::GeneratedHead& head() {
  static const sim::GeneratedHead h = sim::generate_head(sim::HeadParams{});
  return h;
}

TEST(TriangleGrid, MatchesBruteForce) {
  const TriMesh sphere = test::make_icosphere(0.08, 3);
  const TriangleGrid grid(sphere);
  std::mt19937 rng(3u);
  std::uniform_real_distribution<double> u(-0.15, 0.15);
  for (int i = 0; i < 300; ++i) {
    const Vec3 q(u(rng), u(rng), u(rng));
    ClosestPoint fast;
    ASSERT_TRUE(grid.closest_point(q, 1.0, fast));
    EXPECT_NEAR(fast.distance, closest_point_on_mesh(sphere, q).distance, 1e-12);
    ClosestPoint none;
    EXPECT_EQ(grid.closest_point(q, 0.5 * fast.distance, none), false);
  }
}

// B against A = B moved by 5 degrees and ~2 cm: ICP undoes the motion, so only rounding is left.
TEST(CompareSurfaces, RecoversRigidMotion) {
  const TriMesh& b = head().mesh;
  TriMesh a = b;
  const Eigen::Matrix3d R = Eigen::AngleAxisd(5.0 * std::numbers::pi / 180.0, Vec3(1, 2, 0.5).normalized()).matrix();
  const Vec3 t(0.012, -0.01, 0.012);
  transform_mesh(a, R, t);
  auto c = compare_surfaces(a, b, head().landmarks.nose_tip, 0.08);
  ASSERT_TRUE(c.ok()) << c.error().message;
  std::printf("%d ICP iterations, mean %.2e m, max %.2e m, completeness %.4f\n", c->icp_iterations, c->distance.mean,
              c->distance.max, c->completeness);
  EXPECT_LT(c->distance.mean, 0.05e-3);
  EXPECT_NEAR(c->completeness, 1.0, 1e-9);
  EXPECT_TRUE((c->R_ref_a * R).isApprox(Eigen::Matrix3d::Identity(), 1e-5));
}

// A = B with N(0, 1 mm) noise along the normals: the mean unsigned distance is E|N(0,1)| = 0.80 mm
// (the surface is smooth on the 1 mm scale); the tolerance 0.1 mm covers curvature and the
// ~3000-vertex sample (sd of the mean ~0.01 mm).
TEST(CompareSurfaces, NoiseAlongNormalsGivesMeanAbsoluteNoise) {
  const TriMesh& b = head().mesh;
  TriMesh a = b;
  const std::vector<Vec3> n = test::vertex_normals(b);
  std::mt19937 rng(11u);
  std::normal_distribution<double> gauss(0.0, 0.001);
  for (std::size_t i = 0; i < a.num_vertices(); ++i) a.vertices[i] += gauss(rng) * n[i];
  auto c = compare_surfaces(a, b, head().landmarks.nose_tip, 0.08);
  ASSERT_TRUE(c.ok()) << c.error().message;
  std::printf("mean %.3f mm, sd %.3f, median %.3f, p95 %.3f, max %.3f, signed %.3f mm, completeness %.4f\n",
              c->distance.mean * 1e3, c->distance.sd * 1e3, c->distance.median * 1e3, c->distance.p95 * 1e3,
              c->distance.max * 1e3, c->signed_mean_m * 1e3, c->completeness);
  EXPECT_NEAR(c->distance.mean, 0.8e-3, 0.1e-3);
  EXPECT_NEAR(c->distance.median, 0.674e-3, 0.1e-3);  // median |N(0,1)| = 0.674
  EXPECT_NEAR(c->signed_mean_m, 0.0, 0.1e-3);
  EXPECT_GT(c->completeness, 0.99);
}

TEST(CompareSurfaces, RejectsBadInput) {
  const TriMesh empty;
  auto c = compare_surfaces(empty, head().mesh, head().landmarks.nose_tip, 0.08);
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.error().code, ErrorCode::kInvalidArgument);
}

}  // namespace
}  // namespace fm
