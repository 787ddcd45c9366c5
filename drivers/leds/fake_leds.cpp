#include "drivers/leds/fake_leds.h"

#include <utility>

namespace fm {

Status FakeLeds::set(const LedLevels& levels, std::int64_t now_ms) {
  if (fail_next_) {
    Error e = std::move(*fail_next_);
    fail_next_.reset();
    return e;
  }
  timeline_.push_back({now_ms, levels});
  return {};
}

std::vector<LedState> FakeLeds::state_sequence() const {
  std::vector<LedState> seq;
  seq.reserve(states_.size());
  for (const Shown& s : states_) seq.push_back(s.state);
  return seq;
}

LedLevels FakeLeds::levels_at(std::int64_t t_ms) const noexcept {
  LedLevels l;
  for (const Change& c : timeline_) {
    if (c.t_ms > t_ms) break;
    l = c.levels;
  }
  return l;
}

void FakeLeds::clear() noexcept {
  timeline_.clear();
  states_.clear();
}

}  // namespace fm
