#include "drivers/leds/capture_hint.h"

#include <gtest/gtest.h>

namespace fm {
namespace {

// Frames every 33 ms at distance d from t; returns the state after them.
LedState frames(CaptureHint& h, std::int64_t& t, std::optional<double> d, int n, bool fast = false) {
  LedState s = h.shown();
  for (int k = 0; k < n; ++k, t += 33) s = h.update(CaptureView{d, fast}, t);
  return s;
}

TEST(CaptureHint, InsideTheLimitsIsScanning) {
  CaptureHint h;
  std::int64_t t = 0;
  EXPECT_EQ(frames(h, t, 0.8, 30), LedState::kScanning);
  EXPECT_EQ(frames(h, t, 0.61, 30), LedState::kScanning);
  EXPECT_EQ(frames(h, t, 0.99, 30), LedState::kScanning);
}

TEST(CaptureHint, EachHintAfterItHeld300Ms) {
  CaptureHint h;
  std::int64_t t = 0;
  (void)frames(h, t, 0.8, 10);
  EXPECT_EQ(frames(h, t, 0.5, 9), LedState::kScanning);  // 264 ms: not yet
  EXPECT_EQ(frames(h, t, 0.5, 2), LedState::kTooClose);
  EXPECT_EQ(frames(h, t, 1.2, 20), LedState::kTooFar);
  EXPECT_EQ(frames(h, t, std::nullopt, 20), LedState::kFaceNotInView);
  EXPECT_EQ(frames(h, t, 0.8, 20, /*fast=*/true), LedState::kHoldStill);
  EXPECT_EQ(frames(h, t, 0.5, 20, /*fast=*/true), LedState::kTooClose);  // distance first
  EXPECT_EQ(frames(h, t, 0.8, 20), LedState::kScanning);
}

TEST(CaptureHint, AFlickeringHeadDoesNotFlickerTheLeds) {
  CaptureHint h;
  std::int64_t t = 0;
  // Alternating frames across the far limit: never 300 ms of either.
  for (int k = 0; k < 60; ++k, t += 33) EXPECT_EQ(h.update(CaptureView{k % 2 ? 1.01 : 0.99, false}, t), LedState::kScanning);
}

TEST(CaptureHint, Hysteresis) {
  CaptureHint h;
  std::int64_t t = 0;
  EXPECT_EQ(frames(h, t, 1.05, 20), LedState::kTooFar);
  EXPECT_EQ(frames(h, t, 0.98, 20), LedState::kTooFar);   // within 3 cm of the limit: still too far
  EXPECT_EQ(frames(h, t, 0.96, 20), LedState::kScanning);
  EXPECT_EQ(frames(h, t, 0.59, 20), LedState::kTooClose);
  EXPECT_EQ(frames(h, t, 0.62, 20), LedState::kTooClose);
  EXPECT_EQ(frames(h, t, 0.64, 20), LedState::kScanning);
}

TEST(CaptureHint, ResetStartsAtScanning) {
  CaptureHint h;
  std::int64_t t = 0;
  EXPECT_EQ(frames(h, t, std::nullopt, 20), LedState::kFaceNotInView);
  h.reset();
  EXPECT_EQ(h.shown(), LedState::kScanning);
}

}  // namespace
}  // namespace fm
