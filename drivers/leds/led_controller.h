// The status LEDs' logic: which state is on display and what each LED does at a given time.
// Pure: no clock and no timer inside. The daemon gives it the time (its CLOCK_MONOTONIC in ms)
// and arms a one-shot TimerFd for the time it returns; the tests give it any times they like.
//
//   show(state, now)  the daemon's state changed (or a scan ended: an outcome)
//   tick(now)         the timer fired
//   both return when tick() must run next (nullopt: steady pattern, no timer needed)
//
// Base states (idle, waiting_for_face, scanning, the pose hints, processing, sensor_missing)
// replace each other. Outcomes (done, not_trusted, error: LedStateLook::hold_ms > 0) show over
// the base state for their hold time, then the base state shows again; a base state with
// ends_outcome (a new scan) cuts an outcome short, idle and sensor_missing wait for its end.
// Showing the base state already shown changes nothing (its rhythm does not restart), so the
// daemon may repeat show() every frame. A pattern's rhythm starts when it is first displayed.
//
// Writes: StatusLeds::set() only when some LED changes; state_shown() when the displayed state
// changes. The first failure of set() is returned once and puts the controller in its
// degraded mode: no more writes and no more ticks (fault() says why).
// Thread-safety: none (the event loop's thread). Allocates: no (the log backend does, once
// per state change).
#pragma once

#include <cstdint>
#include <optional>

#include "algo/core/result.h"
#include "drivers/leds/led_pattern.h"
#include "drivers/leds/led_table.h"
#include "drivers/leds/status_leds.h"

namespace fm {

struct LedTick {
  // When tick() must run next, on the caller's clock (ms); always > the now_ms given.
  // nullopt: nothing changes until the next show().
  std::optional<std::int64_t> next_ms;
};

class LedController {
 public:
  // `leds` is borrowed and must outlive the controller. Nothing is written before show().
  explicit LedController(StatusLeds& leds) noexcept : leds_(leds) {}
  LedController(const LedController&) = delete;
  LedController& operator=(const LedController&) = delete;

  // Pre: now_ms never decreases from one call to the next (FM_ASSERT).
  // Errors: the hardware's (set()), once; then degraded.
  [[nodiscard]] Result<LedTick> show(LedState state, std::int64_t now_ms);
  [[nodiscard]] Result<LedTick> tick(std::int64_t now_ms);

  // The state on display (an outcome, else the base state); nullopt before the first show().
  std::optional<LedState> shown() const noexcept { return shown_; }
  LedState base() const noexcept { return base_; }
  const LedLevels& levels() const noexcept { return levels_; }
  // The hardware's failure that ended the writes, if one happened.
  const std::optional<Error>& fault() const noexcept { return fault_; }

 private:
  Result<LedTick> update(std::int64_t now_ms);

  StatusLeds& leds_;
  bool started_ = false;
  LedState base_ = LedState::kIdle;
  std::optional<LedState> outcome_;
  std::int64_t outcome_start_ms_ = 0, outcome_end_ms_ = 0;
  bool outcome_restart_ = false;         // show() of an outcome: (re)start it even if already shown
  std::optional<LedState> shown_;
  std::int64_t shown_since_ms_ = 0;      // the displayed pattern's time 0
  LedLevels levels_;                     // as last written
  bool written_ = false;
  std::int64_t last_now_ms_ = 0;
  std::optional<Error> fault_;
};

}  // namespace fm
