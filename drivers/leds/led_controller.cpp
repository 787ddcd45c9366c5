#include "drivers/leds/led_controller.h"

#include <algorithm>

#include "algo/core/assert.h"

namespace fm {

Result<LedTick> LedController::show(LedState state, std::int64_t now_ms) {
  FM_ASSERT(!started_ || now_ms >= last_now_ms_, "LedController: time went backwards");
  const LedStateLook& look = led_look(state);
  if (look.hold_ms > 0) {
    outcome_ = state;
    outcome_start_ms_ = now_ms;
    outcome_end_ms_ = now_ms + look.hold_ms;
    outcome_restart_ = true;
  } else {
    base_ = state;
    if (look.ends_outcome) outcome_.reset();
  }
  started_ = true;
  return update(now_ms);
}

Result<LedTick> LedController::tick(std::int64_t now_ms) {
  FM_ASSERT(!started_ || now_ms >= last_now_ms_, "LedController: time went backwards");
  if (!started_) return LedTick{};
  return update(now_ms);
}

Result<LedTick> LedController::update(std::int64_t now_ms) {
  last_now_ms_ = now_ms;
  // The base state resumes at the exact end of the outcome, however late the timer fired.
  std::int64_t switch_ms = now_ms;
  if (outcome_ && now_ms >= outcome_end_ms_) {
    switch_ms = outcome_end_ms_;
    outcome_.reset();
  }
  const LedState want = outcome_ ? *outcome_ : base_;
  if (!shown_ || want != *shown_ || (outcome_ && outcome_restart_)) {
    shown_ = want;
    shown_since_ms_ = outcome_ ? outcome_start_ms_ : switch_ms;
    if (!fault_) leds_.state_shown(want, shown_since_ms_);
  }
  outcome_restart_ = false;
  if (fault_) return LedTick{};

  const LedPattern& pattern = led_look(want).pattern;
  const std::int64_t elapsed_ms = now_ms - shown_since_ms_;
  const LedLevels now_levels = levels_at(pattern, elapsed_ms);
  if (!written_ || now_levels != levels_) {
    if (Status s = leds_.set(now_levels, now_ms); !s) {
      fault_ = s.error();
      return std::move(s).error();
    }
    levels_ = now_levels;
    written_ = true;
  }

  LedTick t;
  if (const auto next = next_change(pattern, elapsed_ms)) t.next_ms = shown_since_ms_ + *next;
  if (outcome_) t.next_ms = std::min(t.next_ms.value_or(outcome_end_ms_), outcome_end_ms_);
  return t;
}

}  // namespace fm
