// Point-to-plane ICP residual (STYLE G7) [Chen & Medioni 1992; KinectFusion section 3.6].
#pragma once

#include <Eigen/Core>

#include "algo/recon/recon_types.h"

namespace fm::recon {

// One correspondence, world frame: frame point p (already moved by the current estimate) with
// normal n_p, model point m with normal n_m. The residual is r = n_m . (p - m); for the update
// p' = p + w x p + t its Jacobian row is J = [p x n_m, n_m] (x = (w, t)).
// Returns false (an outlier) if |p - m| > max_dist_m or n_p . n_m < min_cos.
inline bool point_to_plane_row(const Vec3f& p, const Vec3f& n_p, const Vec3f& m, const Vec3f& n_m, float max_dist_m,
                               float min_cos, Eigen::Matrix<float, 6, 1>& J, float& r) noexcept {
  const Vec3f d = p - m;
  if (d.squaredNorm() > max_dist_m * max_dist_m || n_p.dot(n_m) < min_cos) return false;
  r = n_m.dot(d);
  J.head<3>() = p.cross(n_m);
  J.tail<3>() = n_m;
  return true;
}

}  // namespace fm::recon
