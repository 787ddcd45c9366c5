#include "algo/pose/pose_angles.h"

#include <cmath>
#include <numbers>

namespace fm::pose {

Eigen::Matrix3f frontal_rotation() noexcept { return Eigen::Vector3f(1.0f, -1.0f, -1.0f).asDiagonal(); }

PoseAngles pose_angles(const Eigen::Matrix3f& R_cam_head) noexcept {
  const Eigen::Matrix3f R = frontal_rotation().transpose() * R_cam_head;
  PoseAngles a;
  a.pitch = std::asin(std::fmax(-1.0f, std::fmin(1.0f, -R(1, 2))));
  a.yaw = std::atan2(R(0, 2), R(2, 2));
  a.roll = std::atan2(R(1, 0), R(1, 1));
  return a;
}

Eigen::Matrix3f rotation_from_angles(const PoseAngles& a) noexcept {
  const Eigen::Matrix3f R = (Eigen::AngleAxisf(a.yaw, Eigen::Vector3f::UnitY()) *
                             Eigen::AngleAxisf(a.pitch, Eigen::Vector3f::UnitX()) *
                             Eigen::AngleAxisf(a.roll, Eigen::Vector3f::UnitZ()))
                                .toRotationMatrix();
  return frontal_rotation() * R;
}

float angle_difference(float a, float b) noexcept {
  constexpr float kPi = std::numbers::pi_v<float>;
  float d = std::fmod(a - b, 2.0f * kPi);
  if (d > kPi) d -= 2.0f * kPi;
  if (d <= -kPi) d += 2.0f * kPi;
  return d;
}

}  // namespace fm::pose
