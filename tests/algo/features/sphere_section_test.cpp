#include "algo/features/sphere_section.h"

#include <cmath>
#include <numbers>
#include <vector>

#include <gtest/gtest.h>

#include "tests/support/shapes.h"

namespace fm {
namespace {


// Largest gap between an inscribed mesh with edges up to h and its sphere of radius R: the
// circumradius of an equilateral face is h/sqrt(3), so the gap is R - sqrt(R^2 - h^2/3) ~ h^2/6R.
double inscribed_gap(double R, double h) { return R - std::sqrt(R * R - h * h / 3.0); }

TEST(SphereSection, TriangleArcIsExactInThePlane) {
  // A circle of radius 1 around the origin against the triangle with corners far outside it:
  // the whole circle is inside.
  const Vec3 a(-5, -5, 0), b(5, -5, 0), c(0, 5, 0);
  EXPECT_NEAR(triangle_sphere_arc_length(a, b, c, Vec3(0, 0, 0.6), 1.0), 2 * std::numbers::pi * 0.8, 1e-12);
  // Half-plane cut: triangle whose edge passes through the centre keeps half the circle.
  const Vec3 d(-5, 0, 0), e(5, 0, 0), f(0, 10, 0);
  EXPECT_NEAR(triangle_sphere_arc_length(d, e, f, Vec3::Zero(), 1.0), std::numbers::pi, 1e-12);
  EXPECT_NEAR(triangle_ball_area(d, e, f, Vec3::Zero(), 1.0), 0.5 * std::numbers::pi, 1e-12);
  EXPECT_NEAR(triangle_ball_area(d, e, f, Vec3::Zero(), 100.0), 50.0, 1e-12);  // whole triangle
  EXPECT_EQ(triangle_ball_area(d, e, f, Vec3(0, 0, 2), 1.0), 0.0);
}

TEST(SphereSection, PlaneCirclesAndAnnulusAreExact) {
  TriMesh m = test::make_plane_disk(0.12, 0.002);
  test::jitter_vertices(m, 0.0004, 3u);
  const MeshTopology topo(m);
  const Vec3 center(0.003, -0.002, 0.004);  // off the plane: the circle radius is sqrt(r^2 - h^2)
  std::vector<double> radii, lengths(20);
  for (int i = 1; i <= 20; ++i) radii.push_back(0.1 * i / 20);
  sphere_section_lengths(m, center, radii, lengths);
  for (std::size_t i = 0; i < radii.size(); ++i) {
    const double rho = std::sqrt(radii[i] * radii[i] - center.z() * center.z());
    EXPECT_NEAR(lengths[i], 2 * std::numbers::pi * rho, 1e-9 * 2 * std::numbers::pi * rho) << "radius " << radii[i];
  }
  const double r1 = 0.05, r2 = 0.08;
  const double expected = std::numbers::pi * (r2 * r2 - r1 * r1);
  EXPECT_NEAR(annulus_area(m, center, r1, r2), expected, 1e-9 * expected);
  EXPECT_NEAR(distance_to_boundary(m, topo, Vec3::Zero()), 0.12, 0.002);
  // Below a point 50 mm above the centre, the nearest boundary point is where the circle
  // crosses y = 50 mm: sqrt(120^2 - 50^2) = 109.1 mm away (the whole boundary: 70 mm, above).
  const Vec3 p(0.0, 0.05, 0.0);
  const double below = std::sqrt(0.12 * 0.12 - 0.05 * 0.05);
  EXPECT_NEAR(distance_to_boundary(m, topo, p), 0.07, 0.002);
  EXPECT_NEAR(distance_to_boundary_in_half_space(m, topo, p, Vec3(0, -1, 0)), below, 0.002);
  EXPECT_NEAR(distance_to_boundary_in_half_space(m, topo, p, Vec3(0, -3, 0)), below, 0.002);  // any length
  EXPECT_NEAR(distance_to_boundary_in_half_space(m, topo, p, Vec3(0, 1, 0)), 0.07, 0.002);
  EXPECT_TRUE(std::isinf(distance_to_boundary_in_half_space(m, topo, Vec3(0, 0.2, 0), Vec3(0, 1, 0))));
}

TEST(SphereSection, SphereSectionsMatchTheAnalyticCurve) {
  const double R = 0.1, h = 0.001;
  const TriMesh m = test::make_sphere_with_edge(R, h);
  const Vec3 pole(0, 0, R);  // a vertex of the icosphere construction lies on +z
  const double gap = inscribed_gap(R, 1.3 * h);
  std::vector<double> radii, lengths(10);
  for (int i = 1; i <= 10; ++i) radii.push_back(0.013 * i);
  sphere_section_lengths(m, pole, radii, lengths);
  for (std::size_t i = 0; i < radii.size(); ++i) {
    const double r = radii[i];
    const double rho = r * std::sqrt(1 - r * r / (4 * R * R));
    // The mesh lies up to `gap` inside the sphere: the section circle's radius moves by at most
    // about gap * (R / rho) (the slope of the surface against the cutting sphere).
    const double tol = 2 * std::numbers::pi * gap * R / rho * 2;
    EXPECT_NEAR(lengths[i], 2 * std::numbers::pi * rho, tol) << "radius " << r;
  }
  // Archimedes: the part of a sphere within distance r of a point on it has area pi r^2, so an
  // annulus on the sphere has the same area as in the plane.
  const double r1 = 0.05, r2 = 0.07;
  const double area = std::numbers::pi * (r2 * r2 - r1 * r1);
  const double tol = area * 4 * gap / R + 2 * 2 * std::numbers::pi * r2 * gap * R / (r2 * 0.9);
  EXPECT_NEAR(annulus_area(m, pole, r1, r2), area, tol);
  EXPECT_TRUE(std::isinf(distance_to_boundary(m, MeshTopology(m), pole)));
}

TEST(SphereSection, OpenCylinderSectionThroughAxisPoint) {
  // A sphere centred on the axis of a cylinder (radius a) cuts it in two circles of radius a.
  const double a = 0.05;
  const TriMesh m = test::make_open_cylinder(a, 0.2, 0.001);
  std::vector<double> radii{0.06, 0.08}, lengths(2);
  sphere_section_lengths(m, Vec3::Zero(), radii, lengths);
  // The polygonal cross-section of the mesh has perimeter 2 n a sin(pi/n) < 2 pi a.
  for (double L : lengths) EXPECT_NEAR(L, 2 * 2 * std::numbers::pi * a, 2 * 2 * std::numbers::pi * a * 1e-3);
}

}  // namespace
}  // namespace fm
