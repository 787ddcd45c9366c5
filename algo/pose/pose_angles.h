// Pitch, yaw and roll of a head pose (docs/pose.md). R_cam_head maps head-frame directions to
// the camera (x right, y down, z forward). The reference pose faces the camera upright:
// R0 = diag(1, -1, -1) (head +y = camera -y, head +z = camera -z). R_rel = R0^T R_cam_head is
// the head's rotation expressed in that frontal frame (x = camera right, y = up, z = towards the
// camera), decomposed as R_rel = Ry(yaw) Rx(pitch) Rz(roll):
//   yaw > 0: the face turns towards the camera's right (+x), pitch > 0: the face tilts down,
//   roll > 0: the head tilts counter-clockwise as the camera sees it.
// Radians. Pure functions, no allocation.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace fm::pose {

struct PoseAngles {
  float yaw = 0, pitch = 0, roll = 0;  // radians
};

Eigen::Matrix3f frontal_rotation() noexcept;  // R0
PoseAngles pose_angles(const Eigen::Matrix3f& R_cam_head) noexcept;
Eigen::Matrix3f rotation_from_angles(const PoseAngles& a) noexcept;  // R_cam_head
// a - b wrapped to (-pi, pi].
float angle_difference(float a, float b) noexcept;

}  // namespace fm::pose
