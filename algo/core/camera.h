// Pinhole intrinsics and the Kinect v1 raw-disparity <-> depth conversion (DESIGN.md).
// Camera frame: x right, y down, z forward (metres); pixel (u, v) has its centre at integer
// coordinates, so a point projects to u = fx x / z + cx.
#pragma once

#include <cmath>
#include <cstdint>

#include "algo/core/types.h"

namespace fm {

struct Intrinsics {
  double fx = 575.816, fy = 575.816;  // Kinect v1 depth camera, 640x480 (DESIGN.md)
  double cx = 320.0, cy = 240.0;
  int width = 640, height = 480;

  Vec2 project(const Vec3& p_cam) const { return {fx * p_cam.x() / p_cam.z() + cx, fy * p_cam.y() / p_cam.z() + cy}; }
  Vec3 backproject(double u, double v, double z) const { return {(u - cx) * z / fx, (v - cy) * z / fy, z}; }
};

// libfreenect's raw 11-bit disparity: 2047 means no data. The fit used across libfreenect
// users: z = 1 / (raw * kKinectRawScale + kKinectRawOffset) metres.
inline constexpr std::uint16_t kKinectNoData = 2047;
inline constexpr double kKinectRawScale = -0.0030711016;
inline constexpr double kKinectRawOffset = 3.3309495161;

// Metres for a raw value; 0 for no data (or a raw value beyond the fit's range).
inline double kinect_raw_to_metres(std::uint16_t raw) noexcept {
  if (raw >= kKinectNoData) return 0.0;
  const double inv = raw * kKinectRawScale + kKinectRawOffset;
  return inv > 0.0 ? 1.0 / inv : 0.0;
}

// The raw value whose depth is nearest to z (metres, > 0), unrounded: raw units are 1/8-pixel
// disparity steps, so rounding this quantises depth like the sensor does.
inline double kinect_metres_to_raw(double z) noexcept { return (1.0 / z - kKinectRawOffset) / kKinectRawScale; }

// Depth step of one raw unit at depth z: dz/draw = z^2 * |kKinectRawScale| (1.97 mm at 0.8 m).
inline double kinect_depth_step(double z) noexcept { return z * z * -kKinectRawScale; }

// How a sensor's uint16 depth samples are to be read (sensor-agnostic frames, issue 15):
// libfreenect's raw 11-bit disparity (Kinect v1, fakenect recordings; kKinectNoData = none), or
// depth in millimetres (OpenNI2's PIXEL_FORMAT_DEPTH_1_MM: Asus Xtion, PrimeSense, Orbbec; 0 = none).
enum class DepthEncoding : std::uint8_t { kKinectDisparity11, kMillimetres };

// "kinect_disparity11" | "millimetres".
const char* depth_encoding_name(DepthEncoding e) noexcept;

// Metres for one sample of the given encoding; 0 for no data.
inline double depth_sample_to_metres(DepthEncoding e, std::uint16_t v) noexcept {
  return e == DepthEncoding::kMillimetres ? v * 1e-3 : kinect_raw_to_metres(v);
}

// Axial noise of the Kinect v1 (Nguyen, Izadi, Lovell 2012): sigma_z(z) in metres.
inline double kinect_axial_sigma(double z) noexcept { return 0.0012 + 0.0019 * (z - 0.4) * (z - 0.4); }

}  // namespace fm
