#include "algo/pose/pose_filter.h"

namespace fm::pose {
namespace {

bool is_angle(std::size_t k) noexcept { return k >= 3; }

}  // namespace

const char* filter_state_name(FilterState s) noexcept {
  switch (s) {
    case FilterState::kLost: return "lost";
    case FilterState::kTracking: return "tracking";
    case FilterState::kCoasting: return "coasting";
  }
  return "?";
}

std::array<float, 6> PoseFilter::coordinates(const Pose& T) noexcept {
  const PoseAngles a = pose_angles(T.linear());
  const Vec3f t = T.translation();
  return {t.x(), t.y(), t.z(), a.yaw, a.pitch, a.roll};
}

Pose PoseFilter::pose_from_state() const noexcept {
  Pose T = Pose::Identity();
  T.translation() = Vec3f(axes_[0].x, axes_[1].x, axes_[2].x);
  T.linear() = rotation_from_angles(PoseAngles{axes_[3].x, axes_[4].x, axes_[5].x});
  return T;
}

void PoseFilter::initialise(const std::array<float, 6>& z) noexcept {
  for (std::size_t k = 0; k < 6; ++k) {
    const float r = is_angle(k) ? p_.meas_sigma_rad : p_.meas_sigma_m;
    const float vs = is_angle(k) ? p_.init_rate_sigma_rps : p_.init_vel_sigma_mps;
    axes_[k] = Axis{z[k], 0.0f, r * r, 0.0f, vs * vs};
  }
  state_ = FilterState::kTracking;
  coasted_ = 0;
  rejections_ = 0;
  accepted_ = 1;
}

void PoseFilter::reset() noexcept {
  axes_ = {};
  state_ = FilterState::kLost;
  coasted_ = 0;
  rejections_ = 0;
  accepted_ = 0;
}

Pose PoseFilter::predict_pose(float dt_s) const noexcept {
  Pose T = Pose::Identity();
  std::array<float, 6> x{};
  for (std::size_t k = 0; k < 6; ++k) x[k] = axes_[k].x + dt_s * axes_[k].v;
  T.translation() = Vec3f(x[0], x[1], x[2]);
  T.linear() = rotation_from_angles(PoseAngles{x[3], x[4], x[5]});
  return T;
}

PoseFilterResult PoseFilter::step(const Pose* measurement, float dt_s) noexcept {
  PoseFilterResult out;
  if (state_ == FilterState::kLost) {
    if (measurement != nullptr) {
      initialise(coordinates(*measurement));
      out.accepted = true;
    }
  } else {
    // Predict (constant velocity, white-noise acceleration q: Q = q^2 [dt^4/4 dt^3/2; dt^3/2 dt^2]).
    const float dt = dt_s, dt2 = dt * dt;
    for (std::size_t k = 0; k < 6; ++k) {
      Axis& a = axes_[k];
      const float q = is_angle(k) ? p_.ang_accel_sigma_rps2 : p_.accel_sigma_mps2;
      const float q2 = q * q;
      a.x += dt * a.v;
      const float p00 = a.p00 + 2.0f * dt * a.p01 + dt2 * a.p11 + q2 * dt2 * dt2 * 0.25f;
      const float p01 = a.p01 + dt * a.p11 + q2 * dt2 * dt * 0.5f;
      const float p11 = a.p11 + q2 * dt2;
      a.p00 = p00;
      a.p01 = p01;
      a.p11 = p11;
    }
    bool accept = false;
    if (measurement != nullptr) {
      const std::array<float, 6> z = coordinates(*measurement);
      std::array<float, 6> innov{};
      float d2 = 0;
      for (std::size_t k = 0; k < 6; ++k) {
        const float r = is_angle(k) ? p_.meas_sigma_rad : p_.meas_sigma_m;
        innov[k] = is_angle(k) ? angle_difference(z[k], axes_[k].x) : z[k] - axes_[k].x;
        d2 += innov[k] * innov[k] / (axes_[k].p00 + r * r);
      }
      out.mahalanobis2 = d2;
      accept = d2 <= p_.gate_chi2;
      out.rejected = !accept;
      if (accept) {
        for (std::size_t k = 0; k < 6; ++k) {
          Axis& a = axes_[k];
          const float r = is_angle(k) ? p_.meas_sigma_rad : p_.meas_sigma_m;
          const float s = a.p00 + r * r;
          const float k0 = a.p00 / s, k1 = a.p01 / s;
          a.x += k0 * innov[k];
          a.v += k1 * innov[k];
          const float p00 = (1.0f - k0) * a.p00, p01 = (1.0f - k0) * a.p01, p11 = a.p11 - k1 * a.p01;
          a.p00 = p00;
          a.p01 = p01;
          a.p11 = p11;
        }
        for (std::size_t k = 3; k < 6; ++k) axes_[k].x = angle_difference(axes_[k].x, 0.0f);
        coasted_ = 0;
        rejections_ = 0;
        ++accepted_;
        state_ = FilterState::kTracking;
        out.accepted = true;
      } else {
        ++rejections_;
      }
    }
    if (!accept) {
      ++coasted_;
      state_ = FilterState::kCoasting;
      if (coasted_ > p_.max_coast_frames) {
        reset();
      } else if (rejections_ >= p_.reinit_after_rejections && measurement != nullptr) {
        // The measurements agree with each other but not with the filter (a fast turn the
        // model did not expect): restart from the latest one.
        initialise(coordinates(*measurement));
        out.accepted = true;
        out.rejected = false;
      }
    }
  }
  out.state = state_;
  out.coasted = coasted_;
  if (state_ != FilterState::kLost) {
    out.T_cam_head = pose_from_state();
    out.angles = PoseAngles{axes_[3].x, axes_[4].x, axes_[5].x};
  }
  out.trusted = state_ != FilterState::kLost && coasted_ <= p_.trusted_max_coast && accepted_ >= p_.trusted_min_accepted;
  return out;
}

}  // namespace fm::pose
