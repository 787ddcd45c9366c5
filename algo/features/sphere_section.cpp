#include "algo/features/sphere_section.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>

#include <Eigen/Geometry>

#include "algo/mesh/closest_point.h"

namespace fm {
namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;

// The triangle in 2-D coordinates of its plane, with the origin at the foot of the sphere
// centre; rho is the radius of the circle the sphere cuts in that plane (< 0: no cut).
struct PlaneSection {
  std::array<Vec2, 3> p;
  double rho = -1.0;
};

PlaneSection project(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& center, double radius) {
  PlaneSection s;
  const Vec3 n_raw = (b - a).cross(c - a);
  const double n_norm = n_raw.norm();
  if (n_norm <= 0.0) return s;
  const Vec3 n = n_raw / n_norm;
  const double h = (center - a).dot(n);
  const double rho2 = radius * radius - h * h;
  if (rho2 <= 0.0) return s;
  s.rho = std::sqrt(rho2);
  const Vec3 foot = center - h * n;
  const Vec3 e1 = (b - a).normalized();
  const Vec3 e2 = n.cross(e1);
  const std::array<const Vec3*, 3> corners{&a, &b, &c};
  for (std::size_t k = 0; k < 3; ++k) {
    const Vec3 r = *corners[k] - foot;
    s.p[k] = Vec2(r.dot(e1), r.dot(e2));
  }
  return s;  // counter-clockwise in (e1, e2) because e2 = n x e1
}

double cross2(const Vec2& u, const Vec2& v) { return u.x() * v.y() - u.y() * v.x(); }

// Parameters t in (0, 1) where segment p + t (q - p) meets the circle |x| = rho, ascending.
int segment_circle(const Vec2& p, const Vec2& q, double rho, std::array<double, 2>& t) {
  const Vec2 d = q - p;
  const double A = d.squaredNorm();
  if (A <= 0.0) return 0;
  const double B = p.dot(d);
  const double C = p.squaredNorm() - rho * rho;
  const double disc = B * B - A * C;
  if (disc <= 0.0) return 0;
  const double s = std::sqrt(disc);
  int n = 0;
  for (const double tk : {(-B - s) / A, (-B + s) / A}) {
    if (tk > 0.0 && tk < 1.0) t[static_cast<std::size_t>(n++)] = tk;
  }
  return n;
}

bool inside_triangle(const std::array<Vec2, 3>& p, const Vec2& x) {
  for (std::size_t k = 0; k < 3; ++k) {
    if (cross2(p[(k + 1) % 3] - p[k], x - p[k]) < 0.0) return false;
  }
  return true;
}

// Signed area of triangle (origin, p, q) intersected with the disk |x| <= rho.
double wedge_disk_area(const Vec2& p, const Vec2& q, double rho) {
  std::array<double, 2> t{};
  const int n = segment_circle(p, q, rho, t);
  std::array<Vec2, 4> pts{p, p, p, p};
  int m = 1;
  for (int i = 0; i < n; ++i) pts[static_cast<std::size_t>(m++)] = p + t[static_cast<std::size_t>(i)] * (q - p);
  pts[static_cast<std::size_t>(m++)] = q;
  double area = 0.0;
  for (int i = 0; i + 1 < m; ++i) {
    const Vec2& x = pts[static_cast<std::size_t>(i)];
    const Vec2& y = pts[static_cast<std::size_t>(i + 1)];
    if ((0.5 * (x + y)).squaredNorm() <= rho * rho) {
      area += 0.5 * cross2(x, y);
    } else {
      area += 0.5 * rho * rho * std::atan2(cross2(x, y), x.dot(y));
    }
  }
  return area;
}

double min_max_distance(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& center, double* dmax) {
  *dmax = std::sqrt(std::max({(a - center).squaredNorm(), (b - center).squaredNorm(), (c - center).squaredNorm()}));
  Vec3 bary;
  return (closest_point_on_triangle(center, a, b, c, &bary) - center).norm();
}

}  // namespace

double triangle_sphere_arc_length(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& center, double radius) {
  const PlaneSection s = project(a, b, c, center, radius);
  if (s.rho <= 0.0) return 0.0;
  std::array<double, 6> angles{};
  std::size_t n = 0;
  for (std::size_t k = 0; k < 3; ++k) {
    std::array<double, 2> t{};
    const int m = segment_circle(s.p[k], s.p[(k + 1) % 3], s.rho, t);
    for (int i = 0; i < m; ++i) {
      const Vec2 x = s.p[k] + t[static_cast<std::size_t>(i)] * (s.p[(k + 1) % 3] - s.p[k]);
      angles[n++] = std::atan2(x.y(), x.x());
    }
  }
  if (n == 0) return inside_triangle(s.p, Vec2(s.rho, 0.0)) ? kTwoPi * s.rho : 0.0;
  // At most six crossings: insertion sort (std::sort on a partial std::array trips g++ 12's
  // -Warray-bounds).
  for (std::size_t i = 1; i < n; ++i) {
    for (std::size_t j = i; j > 0 && angles[j] < angles[j - 1]; --j) std::swap(angles[j], angles[j - 1]);
  }
  double length = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double a0 = angles[i];
    const double a1 = i + 1 < n ? angles[i + 1] : angles[0] + kTwoPi;
    const double mid = 0.5 * (a0 + a1);
    if (inside_triangle(s.p, Vec2(s.rho * std::cos(mid), s.rho * std::sin(mid)))) length += (a1 - a0) * s.rho;
  }
  return length;
}

double triangle_ball_area(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& center, double radius) {
  double dmax = 0.0;
  const double dmin = min_max_distance(a, b, c, center, &dmax);
  if (dmin >= radius) return 0.0;
  if (dmax <= radius) return 0.5 * (b - a).cross(c - a).norm();
  const PlaneSection s = project(a, b, c, center, radius);
  if (s.rho <= 0.0) return 0.0;
  double area = 0.0;
  for (std::size_t k = 0; k < 3; ++k) area += wedge_disk_area(s.p[k], s.p[(k + 1) % 3], s.rho);
  return std::abs(area);
}

void sphere_section_lengths(const TriMesh& mesh, const Vec3& center, std::span<const double> radii,
                            std::span<double> lengths) {
  std::fill(lengths.begin(), lengths.end(), 0.0);
  for (const Face& f : mesh.faces) {
    const Vec3& a = mesh.vertices[ix(f[0])];
    const Vec3& b = mesh.vertices[ix(f[1])];
    const Vec3& c = mesh.vertices[ix(f[2])];
    double dmax = 0.0;
    const double dmin = min_max_distance(a, b, c, center, &dmax);
    auto it = std::upper_bound(radii.begin(), radii.end(), dmin);
    for (; it != radii.end() && *it < dmax; ++it) {
      lengths[static_cast<std::size_t>(it - radii.begin())] += triangle_sphere_arc_length(a, b, c, center, *it);
    }
  }
}

double area_inside_ball(const TriMesh& mesh, const Vec3& center, double radius) {
  double area = 0.0;
  for (const Face& f : mesh.faces) {
    area += triangle_ball_area(mesh.vertices[ix(f[0])], mesh.vertices[ix(f[1])], mesh.vertices[ix(f[2])], center,
                               radius);
  }
  return area;
}

double annulus_area(const TriMesh& mesh, const Vec3& center, double r_inner, double r_outer) {
  double area = 0.0;
  for (const Face& f : mesh.faces) {
    const Vec3& a = mesh.vertices[ix(f[0])];
    const Vec3& b = mesh.vertices[ix(f[1])];
    const Vec3& c = mesh.vertices[ix(f[2])];
    area += triangle_ball_area(a, b, c, center, r_outer) - triangle_ball_area(a, b, c, center, r_inner);
  }
  return area;
}

double distance_to_boundary(const TriMesh& mesh, const MeshTopology& topo, const Vec3& p) {
  return distance_to_boundary_in_half_space(mesh, topo, p, Vec3::Zero());  // no clipping
}

double distance_to_boundary_in_half_space(const TriMesh& mesh, const MeshTopology& topo, const Vec3& p,
                                          const Vec3& down_dir) {
  double best = std::numeric_limits<double>::infinity();
  for (const Edge& e : topo.edges()) {
    if (e.face_count != 1) continue;
    const Vec3& a = mesh.vertices[ix(e.v0)];
    const Vec3 d = mesh.vertices[ix(e.v1)] - a;
    // s(t) = (a + t d - p) . down_dir >= 0 on [lo, hi] within [0, 1].
    const double s0 = (a - p).dot(down_dir), ds = d.dot(down_dir);
    double lo = 0.0, hi = 1.0;
    if (ds > 0.0) {
      lo = std::max(lo, -s0 / ds);
    } else if (ds < 0.0) {
      hi = std::min(hi, -s0 / ds);
    } else if (s0 < 0.0) {
      continue;
    }
    if (lo > hi) continue;
    const double t = std::clamp((p - a).dot(d) / std::max(d.squaredNorm(), 1e-300), lo, hi);
    best = std::min(best, (a + t * d - p).norm());
  }
  return best;
}

}  // namespace fm
