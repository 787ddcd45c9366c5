// Image-sized buffers and poses shared by the reconstruction stages (float, STYLE G22).
// Frames: "cam" = the depth camera (x right, y down, z forward, metres); "world" = the volume
// frame, which is the camera frame of the first fused frame carried along with the head (the
// sensor is fixed and the head moves, so T_world_cam is the inverse of the head motion).
#pragma once

#include <cmath>
#include <cstddef>
#include <limits>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "algo/core/camera.h"

namespace fm::recon {

using Vec3f = Eigen::Vector3f;
using Pose = Eigen::Isometry3f;  // rigid transform, T_a_b maps b coordinates to a

inline constexpr int kPyramidLevels = 3;

// Invalid vertices / normals carry a NaN x component (a valid point can have any coordinates).
inline Vec3f invalid_vec3f() noexcept { return {std::numeric_limits<float>::quiet_NaN(), 0.0f, 0.0f}; }
inline bool is_valid(const Vec3f& v) noexcept { return !std::isnan(v.x()); }

// Float pinhole intrinsics of one pyramid level.
struct LevelIntrinsics {
  float fx = 0, fy = 0, cx = 0, cy = 0;
  int width = 0, height = 0;

  Vec3f backproject(int u, int v, float z) const noexcept {
    return {(static_cast<float>(u) - cx) * z / fx, (static_cast<float>(v) - cy) * z / fy, z};
  }
};

// Level 0 = full resolution. `block_centred`: true for 2x2 block averages (the centre of a level
// l pixel sits at 2^l u + (2^l - 1)/2 in level-0 pixels), false for plain subsampling (pixel
// (2^l u, 2^l v) of level 0).
inline LevelIntrinsics level_intrinsics(const Intrinsics& intr, int level, bool block_centred) {
  const float s = static_cast<float>(1 << level);
  const float shift = block_centred ? (s - 1.0f) / 2.0f : 0.0f;
  LevelIntrinsics li;
  li.fx = static_cast<float>(intr.fx) / s;
  li.fy = static_cast<float>(intr.fy) / s;
  li.cx = (static_cast<float>(intr.cx) - shift) / s;
  li.cy = (static_cast<float>(intr.cy) - shift) / s;
  li.width = intr.width >> level;
  li.height = intr.height >> level;
  return li;
}

// An inclusive rectangle of pixels.
struct PixelBox {
  int u0 = 0, v0 = 0, u1 = -1, v1 = -1;  // empty by default
  bool empty() const noexcept { return u1 < u0 || v1 < v0; }
};

// Vertex and normal map of one level, row-major, width*height entries each; invalid entries
// are invalid_vec3f(). Sized once (resize()), then rewritten in place.
struct PointNormalMap {
  int width = 0, height = 0;
  std::vector<Vec3f> vertices;
  std::vector<Vec3f> normals;

  void resize(int w, int h) {
    width = w;
    height = h;
    const auto n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
    vertices.assign(n, invalid_vec3f());
    normals.assign(n, invalid_vec3f());
  }
  std::size_t index(int u, int v) const noexcept {
    return static_cast<std::size_t>(v) * static_cast<std::size_t>(width) + static_cast<std::size_t>(u);
  }
};

// Geodesic size of a rotation (radians) and length of a translation (metres) of a relative pose.
inline float rotation_angle_rad(const Pose& T) noexcept {
  const float c = (T.linear().trace() - 1.0f) * 0.5f;
  return std::acos(std::fmax(-1.0f, std::fmin(1.0f, c)));
}
inline float translation_m(const Pose& T) noexcept { return T.translation().norm(); }

}  // namespace fm::recon
