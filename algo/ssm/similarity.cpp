#include "algo/ssm/similarity.h"

#include <Eigen/SVD>

#include "algo/core/assert.h"

namespace fm::ssm {

Similarity umeyama(std::span<const Vec3> src, std::span<const Vec3> dst, std::span<const double> weights,
                   bool with_scale) {
  FM_ASSERT(src.size() == dst.size(), "umeyama: sizes differ");
  FM_ASSERT(weights.empty() || weights.size() == src.size(), "umeyama: weight count");
  auto w = [&](std::size_t i) { return weights.empty() ? 1.0 : weights[i]; };
  double wsum = 0.0;
  Vec3 ms = Vec3::Zero(), md = Vec3::Zero();
  for (std::size_t i = 0; i < src.size(); ++i) {
    wsum += w(i);
    ms += w(i) * src[i];
    md += w(i) * dst[i];
  }
  FM_ASSERT(wsum > 0.0, "umeyama: no weight");
  ms /= wsum;
  md /= wsum;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  double var_src = 0.0;
  for (std::size_t i = 0; i < src.size(); ++i) {
    const Vec3 a = src[i] - ms, b = dst[i] - md;
    cov += w(i) * b * a.transpose();
    var_src += w(i) * a.squaredNorm();
  }
  cov /= wsum;
  var_src /= wsum;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Vector3d d(1.0, 1.0, 1.0);
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0.0) d.z() = -1.0;
  Similarity out;
  out.R = svd.matrixU() * d.asDiagonal() * svd.matrixV().transpose();
  out.scale = with_scale && var_src > 0.0 ? svd.singularValues().dot(d) / var_src : 1.0;
  out.t = md - out.scale * (out.R * ms);
  return out;
}

}  // namespace fm::ssm
