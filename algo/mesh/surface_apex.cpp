#include "algo/mesh/surface_apex.h"

#include <cmath>

#include <Eigen/Cholesky>

#include "algo/core/assert.h"

namespace fm {

std::optional<Vec3> paraboloid_apex(std::span<const Vec3> vertices, std::span<const std::uint8_t> skip, const Vec3& top,
                                    const Vec3& dir, double sigma) {
  FM_ASSERT(sigma > 0.0 && dir.squaredNorm() > 0.0, "paraboloid_apex: sigma and dir must be non-zero");
  FM_ASSERT(skip.empty() || skip.size() == vertices.size(), "paraboloid_apex: one skip flag per vertex");
  const double reach = 2.0 * sigma;
  const Vec3 z = dir.normalized();
  const Vec3 a = std::abs(z.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY();
  const Vec3 x = (a - a.dot(z) * z).normalized(), y = z.cross(x);
  Vec3 centre = top;
  for (int it = 0; it < 3; ++it) {
    Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
    int n = 0;
    for (std::size_t v = 0; v < vertices.size(); ++v) {
      if (!skip.empty() && skip[v] != 0) continue;
      const Vec3 d = vertices[v] - centre;
      const double u = d.dot(x), w = d.dot(y), h = d.dot(z), r2 = u * u + w * w;
      if (r2 > reach * reach || std::abs(h) > reach) continue;
      const double g = std::exp(-0.5 * r2 / (sigma * sigma));
      Eigen::Matrix<double, 6, 1> row;
      row << 1.0, u, w, u * u, u * w, w * w;
      A.selfadjointView<Eigen::Lower>().rankUpdate(row, g);
      b += g * h * row;
      ++n;
    }
    if (n < 12) return std::nullopt;
    const Eigen::Matrix<double, 6, 1> c = A.selfadjointView<Eigen::Lower>().ldlt().solve(b);
    Eigen::Matrix2d H;
    H << 2.0 * c[3], c[4], c[4], 2.0 * c[5];
    if (!(H(0, 0) < 0.0 && H.determinant() > 0.0)) return std::nullopt;  // no maximum
    const Eigen::Vector2d s = -H.inverse() * Eigen::Vector2d(c[1], c[2]);
    if (!s.allFinite() || s.norm() > sigma) return std::nullopt;
    const double h = c[0] + c[1] * s[0] + c[2] * s[1] + c[3] * s[0] * s[0] + c[4] * s[0] * s[1] + c[5] * s[1] * s[1];
    centre += s[0] * x + s[1] * y + h * z;
    const Vec3 moved = centre - top;
    if ((moved - moved.dot(z) * z).norm() > reach) return std::nullopt;
  }
  return centre;
}

}  // namespace fm
