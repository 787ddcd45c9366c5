#include "algo/mesh/closest_point.h"

#include <random>

#include <gtest/gtest.h>

#include "tests/support/shapes.h"

namespace fm {
namespace {

TEST(ClosestPoint, RegionsOfATriangle) {
  const Vec3 a(0, 0, 0), b(1, 0, 0), c(0, 1, 0);
  Vec3 bary;
  EXPECT_TRUE(closest_point_on_triangle(Vec3(0.2, 0.2, 3), a, b, c, &bary).isApprox(Vec3(0.2, 0.2, 0)));
  EXPECT_NEAR(bary.sum(), 1.0, 1e-15);
  EXPECT_TRUE(closest_point_on_triangle(Vec3(-1, -1, 0), a, b, c, &bary).isApprox(a));
  EXPECT_TRUE(closest_point_on_triangle(Vec3(2, -0.5, 1), a, b, c, &bary).isApprox(b));
  EXPECT_TRUE(closest_point_on_triangle(Vec3(0.5, -2, 0), a, b, c, &bary).isApprox(Vec3(0.5, 0, 0)));
  EXPECT_TRUE(closest_point_on_triangle(Vec3(1, 1, 0), a, b, c, &bary).isApprox(Vec3(0.5, 0.5, 0)));
}

// Property: no point of the triangle (random barycentric samples) is closer than the answer.
TEST(ClosestPoint, NoSampleIsCloser) {
  std::mt19937 rng(12345u);
  std::uniform_real_distribution<double> u(-1.0, 1.0), w(0.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    const Vec3 a(u(rng), u(rng), u(rng)), b(u(rng), u(rng), u(rng)), c(u(rng), u(rng), u(rng));
    const Vec3 p(2 * u(rng), 2 * u(rng), 2 * u(rng));
    Vec3 bary;
    const double d = (closest_point_on_triangle(p, a, b, c, &bary) - p).norm();
    for (int s = 0; s < 200; ++s) {
      double x = w(rng), y = w(rng);
      if (x + y > 1) x = 1 - x, y = 1 - y;
      EXPECT_LE(d, (a + x * (b - a) + y * (c - a) - p).norm() + 1e-12);
    }
  }
}

TEST(ClosestPoint, OnSphereMeshProjectsRadially) {
  const TriMesh m = test::make_icosphere(0.1, 4);
  const Vec3 p(0.03, 0.04, 0.5);
  const ClosestPoint cp = closest_point_on_mesh(m, p);
  // The inscribed mesh lies within h^2/(2R) of the sphere; the answer is near the radial point.
  EXPECT_LT((cp.position - 0.1 * p.normalized()).norm(), 1e-3);
  EXPECT_NEAR(cp.distance, (cp.position - p).norm(), 1e-12);
  EXPECT_TRUE(surface_position(m, cp.where).isApprox(cp.position, 1e-12));
}

}  // namespace
}  // namespace fm
