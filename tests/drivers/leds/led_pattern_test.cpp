#include "drivers/leds/led_pattern.h"

#include <gtest/gtest.h>

namespace fm {
namespace {

LedPattern green(LedWave w) {
  LedPattern p;
  p[LedRole::kGreen] = w;
  return p;
}

TEST(LedPattern, OffAndOnNeverChange) {
  LedPattern p;
  p[LedRole::kAmber] = LedWave{.mode = LedMode::kOn};
  for (std::int64_t t : {0, 1, 999, 123456789}) {
    EXPECT_EQ(to_string(levels_at(p, t)), ".A.") << t;
    EXPECT_FALSE(next_change(p, t).has_value());
  }
}

TEST(LedPattern, BlinkPeriodAndDuty) {
  const LedPattern p = green({.mode = LedMode::kBlink, .period_ms = 1000, .on_ms = 300});
  EXPECT_TRUE(levels_at(p, 0)[LedRole::kGreen]);
  EXPECT_TRUE(levels_at(p, 299)[LedRole::kGreen]);
  EXPECT_FALSE(levels_at(p, 300)[LedRole::kGreen]);
  EXPECT_FALSE(levels_at(p, 999)[LedRole::kGreen]);
  EXPECT_TRUE(levels_at(p, 1000)[LedRole::kGreen]);
  EXPECT_TRUE(levels_at(p, 5299)[LedRole::kGreen]);
  EXPECT_FALSE(levels_at(p, 5300)[LedRole::kGreen]);
  EXPECT_EQ(next_change(p, 0), 300);
  EXPECT_EQ(next_change(p, 299), 300);
  EXPECT_EQ(next_change(p, 300), 1000);
  EXPECT_EQ(next_change(p, 999), 1000);
  EXPECT_EQ(next_change(p, 1000), 1300);
}

TEST(LedPattern, BlinkPhase) {
  const LedPattern p = green({.mode = LedMode::kBlink, .period_ms = 1000, .on_ms = 500, .phase_ms = 500});
  EXPECT_FALSE(levels_at(p, 0)[LedRole::kGreen]);
  EXPECT_FALSE(levels_at(p, 499)[LedRole::kGreen]);
  EXPECT_TRUE(levels_at(p, 500)[LedRole::kGreen]);
  EXPECT_TRUE(levels_at(p, 999)[LedRole::kGreen]);
  EXPECT_FALSE(levels_at(p, 1000)[LedRole::kGreen]);
  EXPECT_EQ(next_change(p, 0), 500);
  EXPECT_EQ(next_change(p, 500), 1000);
}

TEST(LedPattern, NextChangeIsTheEarliestOfAllLeds) {
  LedPattern p;
  p[LedRole::kGreen] = {.mode = LedMode::kBlink, .period_ms = 1000, .on_ms = 500};
  p[LedRole::kRed] = {.mode = LedMode::kBlink, .period_ms = 400, .on_ms = 200};
  EXPECT_EQ(next_change(p, 0), 200);
  EXPECT_EQ(next_change(p, 450), 500);
  // Every change is where next_change says, and nothing changes in between.
  std::int64_t t = 0;
  for (int k = 0; k < 50; ++k) {
    const auto n = next_change(p, t);
    ASSERT_TRUE(n.has_value());
    ASSERT_GT(*n, t);
    for (std::int64_t u = t + 1; u < *n; ++u) ASSERT_EQ(levels_at(p, u), levels_at(p, t)) << u;
    ASSERT_NE(levels_at(p, *n), levels_at(p, *n - 1)) << *n;
    t = *n;
  }
}

TEST(LedPattern, Validity) {
  EXPECT_TRUE(is_valid(LedPattern{}));
  EXPECT_TRUE(is_valid(green({.mode = LedMode::kBlink, .period_ms = 10, .on_ms = 1, .phase_ms = 9})));
  EXPECT_FALSE(is_valid(green({.mode = LedMode::kBlink, .period_ms = 10, .on_ms = 0})));
  EXPECT_FALSE(is_valid(green({.mode = LedMode::kBlink, .period_ms = 10, .on_ms = 10})));
  EXPECT_FALSE(is_valid(green({.mode = LedMode::kBlink, .period_ms = 10, .on_ms = 5, .phase_ms = 10})));
  EXPECT_FALSE(is_valid(green({.mode = LedMode::kBlink, .period_ms = 0, .on_ms = 0})));
}

TEST(LedPattern, Text) {
  LedLevels l;
  EXPECT_EQ(to_string(l), "...");
  l[LedRole::kGreen] = true;
  l[LedRole::kRed] = true;
  EXPECT_EQ(to_string(l), "G.R");
  LedPattern p;
  p[LedRole::kGreen] = {.mode = LedMode::kBlink, .period_ms = 1000, .on_ms = 500, .phase_ms = 250};
  p[LedRole::kRed] = {.mode = LedMode::kOn};
  EXPECT_EQ(describe(p), "green blinks 500 ms every 1000 ms from +250 ms, amber off, red on");
}

}  // namespace
}  // namespace fm
