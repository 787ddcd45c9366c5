// Similarity transforms x -> s R x + t and their least-squares estimate from point pairs
// (Umeyama 1991), used by Procrustes alignment and by the model fit's pose step.
#pragma once

#include <span>

#include <Eigen/Core>

#include "algo/core/types.h"

namespace fm::ssm {

struct Similarity {
  double scale = 1.0;
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Vec3 t = Vec3::Zero();

  Vec3 apply(const Vec3& x) const { return scale * (R * x) + t; }
};

// The similarity minimising sum_i w_i |s R src_i + t - dst_i|^2 (R a proper rotation).
// `with_scale` false fixes s = 1 (rigid). Pre: equal sizes; weights empty (all 1) or the same
// size, non-negative with a positive sum; at least 3 non-collinear points. No allocation.
Similarity umeyama(std::span<const Vec3> src, std::span<const Vec3> dst, std::span<const double> weights,
                   bool with_scale);

}  // namespace fm::ssm
