// Which LED state a capture shows, from the pose stage's view of the head in each frame:
// scanning, or a hint (face not in view, too close, too far, hold still). The near and far
// limits of issue 17 (0.6 and 1.0 m) with a little hysteresis, and a new hint shown only once
// it held for settle_ms: at 30 frames a second a head at a limit would otherwise flicker the
// LEDs between two states faster than a person can read either.
// Pure (the caller's time), no allocation. One per scan: reset() at each scan.start.
#pragma once

#include <cstdint>
#include <optional>

#include "drivers/leds/led_table.h"

namespace fm {

struct CaptureView {
  // The face's distance from the sensor (the pose stage's T_cam_head translation, metres);
  // nullopt when no face is tracked this frame.
  std::optional<double> head_distance_m;
  bool moving_too_fast = false;  // the caller's judgement (head speed, tracking quality)
};

struct CaptureHintLimits {
  double near_m = 0.6;          // nearer: too close
  double far_m = 1.0;           // farther: too far
  double hysteresis_m = 0.03;   // a hint ends only this far back inside the limits
  std::int32_t settle_ms = 300; // a new state must hold this long to be shown
};

class CaptureHint {
 public:
  explicit CaptureHint(const CaptureHintLimits& limits = {}) noexcept : limits_(limits) {}
  void reset() noexcept;
  // This frame's view; returns the state to show (kScanning, kFaceNotInView, kTooClose, kTooFar
  // or kHoldStill; in that order of priority, the face first). Pre: now_ms never decreases.
  LedState update(const CaptureView& view, std::int64_t now_ms) noexcept;
  LedState shown() const noexcept { return shown_; }

 private:
  LedState raw(const CaptureView& view) const noexcept;

  CaptureHintLimits limits_;
  LedState shown_ = LedState::kScanning;
  LedState candidate_ = LedState::kScanning;
  std::int64_t candidate_since_ms_ = 0;
};

}  // namespace fm
