#include "drivers/leds/capture_hint.h"

namespace fm {

void CaptureHint::reset() noexcept {
  shown_ = LedState::kScanning;
  candidate_ = LedState::kScanning;
  candidate_since_ms_ = 0;
}

LedState CaptureHint::raw(const CaptureView& view) const noexcept {
  if (!view.head_distance_m) return LedState::kFaceNotInView;
  const double d = *view.head_distance_m;
  // Hysteresis: a distance hint on display holds until the head is hysteresis_m back inside.
  const double near = limits_.near_m + (shown_ == LedState::kTooClose ? limits_.hysteresis_m : 0.0);
  const double far = limits_.far_m - (shown_ == LedState::kTooFar ? limits_.hysteresis_m : 0.0);
  if (d < near) return LedState::kTooClose;
  if (d > far) return LedState::kTooFar;
  if (view.moving_too_fast) return LedState::kHoldStill;
  return LedState::kScanning;
}

LedState CaptureHint::update(const CaptureView& view, std::int64_t now_ms) noexcept {
  const LedState r = raw(view);
  if (r == shown_) {
    candidate_ = r;
    return shown_;
  }
  if (r != candidate_) {
    candidate_ = r;
    candidate_since_ms_ = now_ms;
  }
  if (now_ms - candidate_since_ms_ >= limits_.settle_ms) shown_ = r;
  return shown_;
}

}  // namespace fm
