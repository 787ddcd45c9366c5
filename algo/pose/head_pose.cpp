#include "algo/pose/head_pose.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/Cholesky>

#include "algo/core/outer_product.h"
#include "algo/pose/pose_angles.h"

namespace fm::pose {
namespace {

constexpr float kDegToRad = std::numbers::pi_v<float> / 180.0f;

struct Association {
  bool ok = false;
  Vec3f p_cam, q, nq;
};

// The frame point at the pixel where p_cam projects, if valid and its normal agrees with n_cam.
inline Association associate(const recon::PointNormalMap& map, const recon::LevelIntrinsics& li, const Vec3f& p_cam,
                             const Vec3f& n_cam, float cos_max) noexcept {
  Association a;
  if (p_cam.z() <= 0.1f) return a;
  const int u = static_cast<int>(std::lround(li.fx * p_cam.x() / p_cam.z() + li.cx));
  const int v = static_cast<int>(std::lround(li.fy * p_cam.y() / p_cam.z() + li.cy));
  if (u < 0 || v < 0 || u >= li.width || v >= li.height) return a;
  const std::size_t i = map.index(u, v);
  const Vec3f& q = map.vertices[i];
  const Vec3f& nq = map.normals[i];
  if (!recon::is_valid(q) || !recon::is_valid(nq)) return a;
  if (nq.dot(n_cam) < cos_max) return a;
  a.ok = true;
  a.p_cam = p_cam;
  a.q = q;
  a.nq = nq;
  return a;
}

// Model normal faces the camera (the point is on the visible side).
inline bool faces_camera(const Vec3f& p_cam, const Vec3f& n_cam) noexcept { return n_cam.dot(p_cam) < 0.0f; }

}  // namespace

HeadPoseEstimator::HeadPoseEstimator(const FaceModel& model, const HeadPoseParams& p) : p_(p) {
  std::vector<std::size_t> kept;
  int k = 0;
  for (std::size_t i = 0; i < model.size(); ++i) {
    if (model.region[i] != FaceRegion::kFace) continue;
    if (model.normals[i].z() < p_.min_normal_z || std::fabs(model.points[i].x()) > p_.max_abs_x_m) continue;
    if (k++ % p_.model_stride != 0) continue;
    points_.push_back(model.points[i]);
    normals_.push_back(model.normals[i]);
    kept.push_back(i);
  }
  num_modes_ = std::min(model.num_modes, kMaxShapeModes);
  for (int m = 0; m < num_modes_; ++m) {
    for (const std::size_t i : kept) modes_.push_back(model.mode(m, i));
  }
}

Vec3f HeadPoseEstimator::shaped(std::size_t i, const ShapeCoeffs& c) const noexcept {
  Vec3f p = points_[i];
  for (int m = 0; m < num_modes_; ++m) p += c.b[static_cast<std::size_t>(m)] * modes_[static_cast<std::size_t>(m) * points_.size() + i];
  return p;
}

HeadPose HeadPoseEstimator::fit(const recon::PointNormalMap& map, const recon::LevelIntrinsics& li, const Pose& initial,
                                float scale, const ShapeCoeffs& shape, int iterations, bool shrink,
                                bool with_shape, const SensorDepth* sensor) const noexcept {
  const bool fit_shape = with_shape && p_.estimate_shape && num_modes_ > 0 &&
                         std::fabs(pose_angles(initial.linear()).yaw) <= p_.max_shape_yaw_deg * kDegToRad;
  // The rigid fit solves 7 unknowns, not 7 + kMaxShapeModes (x 6 the cost per point).
  return fit_shape ? fit_impl<kMaxShapeModes>(map, li, initial, scale, shape, iterations, shrink, sensor)
                   : fit_impl<0>(map, li, initial, scale, shape, iterations, shrink, sensor);
}

template <int K>
HeadPose HeadPoseEstimator::fit_impl(const recon::PointNormalMap& map, const recon::LevelIntrinsics& li, const Pose& initial,
                                     float scale, const ShapeCoeffs& shape, int iterations, bool shrink,
                                     const SensorDepth* sensor) const noexcept {
  // Unknowns: rotation (3), translation (3), log scale, then K shape coefficients; fixed size
  // (no allocation), the unused ones pinned.
  constexpr int kN = 7 + K;
  using Mat = Eigen::Matrix<double, kN, kN>;
  using VecN = Eigen::Matrix<double, kN, 1>;
  float s = scale;
  ShapeCoeffs sh = shape;
  const bool fit_shape = K > 0;
  const int modes = K > 0 ? std::min(num_modes_, K) : 0;
  // Shaped points only when the shape is estimated or not the mean.
  bool shaped_points = fit_shape;
  for (int m = 0; m < num_modes_; ++m) shaped_points = shaped_points || sh.b[static_cast<std::size_t>(m)] != 0.0f;
  auto model_point = [&](std::size_t i) { return shaped_points ? shaped(i, sh) : points_[i]; };
  const std::size_t np = points_.size();
  const float cos_max = std::cos(p_.max_normal_angle_deg * kDegToRad);
  // The frame point stands more than near_occluder_m in front of the model point: an occluder
  // close to the face (a glasses frame), or a feature standing out of the generic model.
  const auto near_occluded = [&](const Association& a) {
    return p_.near_occluder_m > 0.0f && a.p_cam.z() - a.q.z() > p_.near_occluder_m;
  };
  Pose T = initial;
  const float ratio = iterations > 1 ? std::pow(p_.max_dist_end_m / p_.max_dist_start_m, 1.0f / static_cast<float>(iterations - 1)) : 1.0f;
  float tau = shrink ? p_.max_dist_start_m : p_.max_dist_end_m * 2.0f;
  for (int it = 0; it < iterations; ++it) {
    Mat A = Mat::Zero();
    VecN b = VecN::Zero();
    int n = 0;
    const Vec3f c = T.translation();
    for (std::size_t i = 0; i < np; ++i) {
      const Vec3f p_cam = T.linear() * (s * model_point(i)) + c;
      const Vec3f n_cam = T.linear() * normals_[i];
      if (!faces_camera(p_cam, n_cam)) continue;
      const Association a = associate(map, li, p_cam, n_cam, cos_max);
      if (!a.ok || (a.p_cam - a.q).norm() > tau) continue;
      if (near_occluded(a)) continue;
      const float r = a.nq.dot(a.p_cam - a.q);
      VecN J = VecN::Zero();  // (7 + K)
      J.template head<3>() = (a.p_cam - c).cross(a.nq).cast<double>();
      J.template segment<3>(3) = a.nq.cast<double>();
      J(6) = p_.estimate_scale ? static_cast<double>(a.nq.dot(a.p_cam - c)) : 0.0;
      if constexpr (K > 0) {
        const Vec3f nm = s * (T.linear().transpose() * a.nq);  // d r / d b_m = nq . R s mode_m
        for (int m = 0; m < modes; ++m) J(7 + m) = static_cast<double>(nm.dot(modes_[static_cast<std::size_t>(m) * np + i]));
      }
      add_outer_lower(A, J);
      b -= J * static_cast<double>(r);
      ++n;
    }
    if (n < 6) break;
    A = A.template selfadjointView<Eigen::Lower>();
    A.diagonal().array() += static_cast<double>(p_.damping) * static_cast<double>(n);
    // Prior on log scale towards 0 (scale 1); without scale estimation the 7th unknown is pinned.
    const double wp = p_.estimate_scale ? static_cast<double>(p_.scale_prior) * static_cast<double>(n) * 1e-4 : 1.0;
    A(6, 6) += wp;
    b(6) -= wp * static_cast<double>(std::log(s));
    // Prior on the shape towards the shape given (the mean, or the session's estimate); the
    // modes not estimated are pinned.
    for (int m = 0; m < K; ++m) {
      if (m < modes) {
        const auto k = static_cast<std::size_t>(m);
        A(7 + m, 7 + m) += static_cast<double>(p_.shape_prior_m2);
        b(7 + m) -= static_cast<double>(p_.shape_prior_m2) * static_cast<double>(sh.b[k] - shape.b[k]);
      } else {
        A(7 + m, 7 + m) += 1.0;
      }
    }
    const VecN x = A.ldlt().solve(b);
    if (!x.allFinite()) break;
    const Eigen::Vector3f w = x.template head<3>().template cast<float>();
    const float angle = w.norm();
    const Eigen::Matrix3f dR = angle > 0 ? Eigen::AngleAxisf(angle, w / angle).toRotationMatrix() : Eigen::Matrix3f::Identity();
    T.linear() = dR * T.linear();
    T.translation() += x.template segment<3>(3).template cast<float>();
    s = std::fmin(p_.max_scale, std::fmax(p_.min_scale, s * std::exp(static_cast<float>(x(6)))));
    if constexpr (K > 0) {
      for (int m = 0; m < modes; ++m) {
        float& bm = sh.b[static_cast<std::size_t>(m)];
        bm = std::fmin(p_.max_shape_sd, std::fmax(-p_.max_shape_sd, bm + static_cast<float>(x(7 + m))));
      }
    }
    // Re-orthonormalise (float drift over many steps).
    const Eigen::Quaternionf q(T.linear());
    T.linear() = q.normalized().toRotationMatrix();
    if (shrink) tau = std::fmax(p_.max_dist_end_m, tau * ratio);
  }
  // Score at the final pose.
  HeadPose out;
  out.T_cam_head = T;
  out.scale = s;
  out.shape = sh;
  out.shape_fitted = fit_shape;
  int facing = 0, visible = 0, inliers = 0, free_space = 0, occluded = 0;
  double sse = 0;
  for (std::size_t i = 0; i < np; ++i) {
    const Vec3f p_cam = T.linear() * (s * model_point(i)) + T.translation();
    const Vec3f n_cam = T.linear() * normals_[i];
    if (!faces_camera(p_cam, n_cam) || p_cam.z() <= 0.1f) continue;
    ++facing;
    const float u = li.fx * p_cam.x() / p_cam.z() + li.cx, v = li.fy * p_cam.y() / p_cam.z() + li.cy;
    if (u < 0 || v < 0 || u > static_cast<float>(li.width - 1) || v > static_cast<float>(li.height - 1)) continue;
    ++visible;
    {
      const int pu = static_cast<int>(std::lround(u)), pv = static_cast<int>(std::lround(v));
      const Vec3f& q = map.vertices[map.index(pu, pv)];
      if (recon::is_valid(q) && q.z() > p_cam.z() + p_.free_space_m) ++free_space;
    }
    if (sensor != nullptr) {
      const recon::LevelIntrinsics& l0 = sensor->li;
      const int su = static_cast<int>(std::lround(l0.fx * p_cam.x() / p_cam.z() + l0.cx));
      const int sv = static_cast<int>(std::lround(l0.fy * p_cam.y() / p_cam.z() + l0.cy));
      if (su >= 0 && sv >= 0 && su < l0.width && sv < l0.height) {
        const float d = sensor->depth_m[static_cast<std::size_t>(sv) * static_cast<std::size_t>(l0.width) + static_cast<std::size_t>(su)];
        if (d > 0.0f && d < p_cam.z() - p_.occluder_m) {
          ++occluded;
          continue;
        }
      }
    }
    const Association a = associate(map, li, p_cam, n_cam, cos_max);
    if (a.ok && near_occluded(a)) {
      ++occluded;
      continue;
    }
    if (!a.ok || (a.p_cam - a.q).norm() > p_.score_dist_m) continue;
    const float r = a.nq.dot(a.p_cam - a.q);
    sse += static_cast<double>(r) * static_cast<double>(r);
    ++inliers;
  }
  out.inliers = inliers;
  out.occluded_share = visible > 0 ? static_cast<float>(occluded) / static_cast<float>(visible) : 0.0f;
  const int unhidden = visible - occluded;
  out.inlier_share = unhidden > 0 ? static_cast<float>(inliers) / static_cast<float>(unhidden) : 0.0f;
  out.rms_m = inliers > 0 ? static_cast<float>(std::sqrt(sse / inliers)) : 0.0f;
  out.free_space_share = visible > 0 ? static_cast<float>(free_space) / static_cast<float>(visible) : 1.0f;
  out.found = inliers >= p_.min_inliers && out.inlier_share >= p_.min_inlier_share && out.rms_m <= p_.max_rms_m &&
              out.occluded_share <= p_.max_occluded_share &&
              out.free_space_share <= p_.max_free_space_share &&
              static_cast<float>(visible) >= p_.min_in_image_share * static_cast<float>(facing);
  return out;
}

HeadPose HeadPoseEstimator::estimate(const recon::PointNormalMap& map, const recon::LevelIntrinsics& li,
                                     const Vec3f& head_centre_cam, const SensorDepth* sensor) const noexcept {
  HeadPose best;
  float best_score = -1.0f;
  for (std::size_t h = 0; h < p_.yaw_hypotheses_deg.size(); ++h) {
    PoseAngles a;
    a.yaw = p_.yaw_hypotheses_deg[h] * kDegToRad;
    Pose T0 = Pose::Identity();
    T0.linear() = rotation_from_angles(a);
    T0.translation() = head_centre_cam;
    HeadPose r = fit(map, li, T0, 1.0f, ShapeCoeffs{}, p_.iterations, true, false, sensor);
    r.hypothesis = static_cast<int>(h);
    // Score: inliers weighted by their share (many points, well explained) -- a wrong yaw can
    // explain a few points tightly, the right one explains most of the visible face.
    const float score = static_cast<float>(r.inliers) * r.inlier_share;
    if (score > best_score) {
      best_score = score;
      best = r;
    }
  }
  // The winner, refined with the shape (a rigid model: nothing more to fit).
  if (num_modes_ > 0 && p_.estimate_shape && best.inliers > 0 &&
      std::fabs(pose_angles(best.T_cam_head.linear()).yaw) <= p_.max_shape_yaw_deg * kDegToRad) {
    const int h = best.hypothesis;
    best = fit(map, li, best.T_cam_head, best.scale, ShapeCoeffs{}, p_.refine_iterations, false, true, sensor);
    best.hypothesis = h;
  }
  return best;
}

HeadPose HeadPoseEstimator::refine(const recon::PointNormalMap& map, const recon::LevelIntrinsics& li, const Pose& initial,
                                   float scale, int iterations, const ShapeCoeffs& shape, bool fit_shape,
                                   const SensorDepth* sensor) const noexcept {
  return fit(map, li, initial, scale, shape, iterations < 0 ? p_.refine_iterations : iterations, false, fit_shape, sensor);
}

}  // namespace fm::pose
