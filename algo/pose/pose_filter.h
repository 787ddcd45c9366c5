// Kalman filter over the head pose (issue 6, point 2): constant velocity for the head centre
// (x, y, z, metres, camera frame) and the angles (yaw, pitch, roll, radians, pose_angles.h),
// each with its rate. The six coordinates are filtered independently (block-diagonal 12-state
// filter: 2x2 blocks), which is exact for independent white-noise accelerations and keeps the
// update tiny. A measurement is rejected when its squared Mahalanobis distance to the
// prediction (summed over the six innovations, 6 degrees of freedom) exceeds gate_chi2.
// Without an accepted measurement the filter coasts on the prediction for at most
// max_coast_frames frames, then reports lost and restarts from the next measurement.
// Trusted = tracking (not lost) since at least trusted_min_accepted accepted measurements, with
// at most trusted_max_coast consecutive misses.
// Allocates nothing; deterministic; not thread-safe.
#pragma once

#include <array>
#include <cstdint>

#include "algo/pose/face_model.h"
#include "algo/pose/pose_angles.h"

namespace fm::pose {

struct PoseFilterParams {
  float accel_sigma_mps2 = 0.5f;   // white-noise acceleration of the head centre
  float ang_accel_sigma_rps2 = 6.0f;  // of the angles (a 40 deg turn in 1.2 s peaks ~3 rad/s^2)
  float meas_sigma_m = 0.004f;     // measurement noise of the centre
  float meas_sigma_rad = 0.03f;    // of the angles (~1.7 deg)
  float init_vel_sigma_mps = 0.2f;
  float init_rate_sigma_rps = 1.5f;
  float gate_chi2 = 22.46f;        // chi2(6 dof) at 99.9 %
  int max_coast_frames = 10;
  int trusted_max_coast = 2;
  int trusted_min_accepted = 3;     // accepted measurements since the (re)start before trusted
  int reinit_after_rejections = 4;  // this many consecutive rejected (but found) measurements: restart
};

enum class FilterState : std::uint8_t { kLost, kTracking, kCoasting };

const char* filter_state_name(FilterState s) noexcept;

struct PoseFilterResult {
  FilterState state = FilterState::kLost;
  bool trusted = false;
  bool accepted = false;       // the measurement was used
  bool rejected = false;       // a measurement came and failed the gate
  float mahalanobis2 = 0;      // of the measurement, when one came
  Pose T_cam_head = Pose::Identity();  // filtered (valid unless kLost)
  PoseAngles angles;
  int coasted = 0;             // consecutive frames without an accepted measurement
};

class PoseFilter {
 public:
  explicit PoseFilter(const PoseFilterParams& p = {}) : p_(p) {}

  // The prediction for a frame dt_s after the last one (no state change). Pre: not lost.
  Pose predict_pose(float dt_s) const noexcept;
  // One frame: predict by dt_s, then update with `measurement` (nullptr = none).
  PoseFilterResult step(const Pose* measurement, float dt_s) noexcept;
  void reset() noexcept;
  bool tracking() const noexcept { return state_ != FilterState::kLost; }

 private:
  struct Axis {
    float x = 0, v = 0;
    float p00 = 0, p01 = 0, p11 = 0;
  };
  static std::array<float, 6> coordinates(const Pose& T) noexcept;
  Pose pose_from_state() const noexcept;
  void initialise(const std::array<float, 6>& z) noexcept;

  PoseFilterParams p_;
  std::array<Axis, 6> axes_{};
  FilterState state_ = FilterState::kLost;
  int coasted_ = 0;
  int rejections_ = 0;
  int accepted_ = 0;  // accepted measurements since the (re)start
};

}  // namespace fm::pose
