// Frame-to-model tracking: coarse-to-fine projective point-to-plane ICP (KinectFusion section
// 3.6). The frame's vertex/normal maps (camera frame, FramePyramid) are matched, by projection
// into the model's raycast from its pose, against the model's maps (world frame,
// ModelPyramid). The sensor is fixed and the head moves; the estimated T_world_cam is the
// inverse of the head motion since the first frame.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "algo/recon/preprocess.h"
#include "algo/recon/raycast.h"
#include "algo/recon/recon_types.h"

namespace fm::recon {

enum class TrackQuality : std::uint8_t { kGood, kPoor, kLost };

const char* track_quality_name(TrackQuality q) noexcept;

struct IcpParams {
  std::array<int, kPyramidLevels> iterations{10, 5, 4};  // per level, level 0 = finest
  float max_dist_m = 0.02f;     // correspondence rejection
  float max_angle_deg = 25.0f;  // between frame and model normals
  float min_update = 1e-6f;     // stop a level when |rotation| (rad) + |translation| (m) is below
  // Quality, measured at level 0 after the last update. inlier_ratio = inliers / frame points
  // with a normal. Lost if any of: fewer than min_inliers, ratio < lost_ratio, rms > lost_rms_m,
  // a singular system, or a jump from the initial pose above max_jump_deg or moving the pivot
  // (the head centre) by more than max_jump_m. (The translation of T_world_cam itself is not a
  // useful measure: the head turns about its own centre, 0.8 m from the camera, so a 3 deg turn
  // moves the camera pose by 4 cm.)
  // Poor if ratio < good_ratio or rms > good_rms_m; else good.
  int min_inliers = 500;
  float lost_ratio = 0.25f;
  float good_ratio = 0.5f;
  float lost_rms_m = 0.008f;
  float good_rms_m = 0.004f;
  float max_jump_m = 0.03f;
  float max_jump_deg = 10.0f;
};

struct IcpResult {
  Pose T_world_cam = Pose::Identity();  // the estimate; the initial pose when lost
  TrackQuality quality = TrackQuality::kLost;
  int iterations = 0;       // Gauss-Newton steps over all levels
  float rms_m = 0;          // point-to-plane residual of the inliers, level 0
  int inliers = 0;          // level 0
  float inlier_ratio = 0;   // inliers / frame points with a normal, level 0
};

// Normal-equation partial sums of one image row (double): accumulated row by row, then summed
// in row order, so the result does not depend on how rows would be split among threads.
struct IcpPartial {
  Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
  double sse = 0;
  int count = 0;
};

// Preallocated per-row partials for the finest level (smaller levels use a prefix).
struct IcpWorkspace {
  explicit IcpWorkspace(const Intrinsics& intr) : rows(static_cast<std::size_t>(intr.height)) {}
  std::vector<IcpPartial> rows;
};

// Tracks `frame` against `model` starting from `initial` (usually the previous frame's pose,
// which is also model.T_world_cam). pivot_world: the head centre (world frame, metres), where
// the pose jump is measured. Allocates nothing; deterministic; cost O(iterations x frame
// pixels). Pre: frame and model built for the same Intrinsics as ws.
IcpResult icp_track(const IcpParams& p, const ModelPyramid& model, const FramePyramid& frame, const Pose& initial,
                    const Vec3f& pivot_world, IcpWorkspace& ws) noexcept;

}  // namespace fm::recon
