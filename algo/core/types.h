// Small geometric value types shared by every algo module (Eigen only).
#pragma once

#include <cstddef>
#include <cstdint>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace fm {

// Index conversion for the int32 handles of meshes and images (they are never negative
// where this is called; -Wconversion wants the cast spelled out).
constexpr std::size_t ix(std::int32_t i) noexcept { return static_cast<std::size_t>(i); }

using Vec3 = Eigen::Vector3d;  // metres unless a name says otherwise
using Vec2 = Eigen::Vector2d;

// The four landmarks of the method, on the skin, in the mesh frame (metres).
// Left and right are the subject's.
struct FaceLandmarks {
  Vec3 left_eye = Vec3::Zero();
  Vec3 right_eye = Vec3::Zero();
  Vec3 nose_tip = Vec3::Zero();
  Vec3 chin = Vec3::Zero();
};

}  // namespace fm
