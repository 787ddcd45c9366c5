// Shared by the LED tests: drive a LedController as the daemon's TimerFd would.
#pragma once

#include <gtest/gtest.h>

#include <cstdint>
#include <optional>

#include "drivers/leds/led_controller.h"

namespace fm::test {

// Runs the timer from `t` to `end_ms` (inclusive): each tick at the time the previous call
// asked for, `late_ms` late (a loaded loop). Returns the pending tick after end_ms.
inline std::optional<std::int64_t> run_timer(LedController& c, std::optional<std::int64_t> next, std::int64_t end_ms,
                                             std::int64_t late_ms = 0) {
  while (next && *next + late_ms <= end_ms) {
    auto r = c.tick(*next + late_ms);
    EXPECT_TRUE(r.ok()) << r.error().message;
    if (!r.ok()) return std::nullopt;
    next = r->next_ms;
  }
  return next;
}

// show() that must succeed; returns its next tick.
inline std::optional<std::int64_t> show_ok(LedController& c, LedState s, std::int64_t now_ms) {
  auto r = c.show(s, now_ms);
  EXPECT_TRUE(r.ok()) << r.error().message;
  return r.ok() ? r->next_ms : std::nullopt;
}

}  // namespace fm::test
