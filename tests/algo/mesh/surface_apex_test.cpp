#include "algo/mesh/surface_apex.h"

#include <cmath>
#include <functional>
#include <vector>

#include <gtest/gtest.h>

namespace fm {
namespace {

// The vertices of a height field z = f(x, y) on a square lattice of `step` (metres) within
// `radius` of the origin, and the one with the greatest z.
struct Patch {
  std::vector<Vec3> v;
  Vec3 top = Vec3::Zero();
};
Patch lattice(const std::function<double(double, double)>& f, double step, double radius) {
  Patch p;
  const int n = static_cast<int>(radius / step);
  for (int j = -n; j <= n; ++j) {
    for (int i = -n; i <= n; ++i) {
      const double x = i * step, y = j * step;
      if (x * x + y * y > radius * radius) continue;
      p.v.emplace_back(x, y, f(x, y));
      if (p.v.size() == 1 || p.v.back().z() > p.top.z()) p.top = p.v.back();
    }
  }
  return p;
}

// A broad top -- an exact paraboloid with curvature radii 8 and 30 mm, a foreign nose's tip --
// sampled at 1.5 mm with its apex between the vertices: the most anterior vertex is off by a
// fraction of the spacing, the fitted paraboloid is the surface itself, so its apex is exact.
TEST(SurfaceApex, FindsTheApexOfABroadTopBetweenTheVertices) {
  const Vec3 apex(0.0006, -0.0007, 0.0);
  const auto f = [&](double x, double y) { return -std::pow(x - apex.x(), 2) / (2 * 0.008) - std::pow(y - apex.y(), 2) / (2 * 0.030); };
  const Patch p = lattice(f, 0.0015, 0.012);
  EXPECT_GT((p.top - apex).norm(), 0.0005);  // the vertex: quantised to the lattice
  const auto a = paraboloid_apex(p.v, {}, p.top, Vec3::UnitZ(), 0.002);
  ASSERT_TRUE(a.has_value());
  EXPECT_LT((*a - apex).norm(), 1e-9);
}

// A sphere (a cornea, R 8 mm) seen along a direction tilted by 10 degrees: its most anterior
// point along d is centre + R d. The paraboloid leaves out the quartic term r^4 / 8R^3 of the
// sphere, whose slope at r = sigma, sigma^3 / 2R^3, moves the apex by about R times it:
// sigma^3 / 2R^2 = 0.06 mm at sigma 2 mm, the bound asserted.
TEST(SurfaceApex, FollowsTheDirectionOnASphere) {
  const double R = 0.008, sigma = 0.002;
  const Vec3 c(0.0003, 0.0002, -R);
  const auto f = [&](double x, double y) {
    const double r2 = (x - c.x()) * (x - c.x()) + (y - c.y()) * (y - c.y());
    return r2 < R * R ? c.z() + std::sqrt(R * R - r2) : c.z();
  };
  const Patch p = lattice(f, 0.0012, 0.007);
  for (double deg : {0.0, 10.0}) {
    const double t = deg * M_PI / 180.0;
    const Vec3 d(0.0, std::sin(t), std::cos(t));
    Vec3 top = p.v[0];
    for (const Vec3& v : p.v) top = v.dot(d) > top.dot(d) ? v : top;
    const auto a = paraboloid_apex(p.v, {}, top, d, sigma);
    ASSERT_TRUE(a.has_value()) << deg;
    const Vec3 want = c + R * d;
    EXPECT_LT((*a - want).norm(), sigma * sigma * sigma / (2 * R * R)) << deg << " degrees";
  }
}

TEST(SurfaceApex, NoApexWithoutAMaximum) {
  const auto saddle = lattice([](double x, double y) { return (x * x - y * y) / 0.02; }, 0.0015, 0.008);
  EXPECT_FALSE(paraboloid_apex(saddle.v, {}, Vec3::Zero(), Vec3::UnitZ(), 0.002).has_value());
  const auto plane = lattice([](double x, double y) { return 0.1 * x + 0.0 * y; }, 0.0015, 0.008);
  EXPECT_FALSE(paraboloid_apex(plane.v, {}, Vec3::Zero(), Vec3::UnitZ(), 0.002).has_value());
  // A cap whose apex lies 5 mm away across the patch: the fit would leave it.
  const auto off = lattice([](double x, double y) { return -((x - 0.005) * (x - 0.005) + y * y) / 0.02; }, 0.0015, 0.008);
  EXPECT_FALSE(paraboloid_apex(off.v, {}, Vec3::Zero(), Vec3::UnitZ(), 0.001).has_value());
}

TEST(SurfaceApex, NeedsTwelveVerticesAndHonoursTheSkipFlags) {
  const auto cap = lattice([](double x, double y) { return -(x * x + y * y) / 0.02; }, 0.0015, 0.008);
  std::vector<std::uint8_t> skip(cap.v.size(), 0);
  ASSERT_TRUE(paraboloid_apex(cap.v, skip, cap.top, Vec3::UnitZ(), 0.002).has_value());
  // Within 2 sigma = 1.6 mm of the top at a 1.5 mm spacing: the top and its four neighbours.
  EXPECT_FALSE(paraboloid_apex(cap.v, skip, cap.top, Vec3::UnitZ(), 0.0008).has_value());
  std::fill(skip.begin(), skip.end(), std::uint8_t{1});
  EXPECT_FALSE(paraboloid_apex(cap.v, skip, cap.top, Vec3::UnitZ(), 0.002).has_value());
}

}  // namespace
}  // namespace fm
