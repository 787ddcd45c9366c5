// The status LEDs' fake (STYLE G12): records what the lines did, (t, levels), and which state
// was on display, (t, state), for assertions; set() can be made to fail to test the degraded
// mode. Tests only (and the daemon's replay end-to-end test); it grows without bound.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "drivers/leds/status_leds.h"

namespace fm {

class FakeLeds final : public StatusLeds {
 public:
  struct Change {
    std::int64_t t_ms;
    LedLevels levels;
  };
  struct Shown {
    std::int64_t t_ms;
    LedState state;
  };

  Status set(const LedLevels& levels, std::int64_t now_ms) override;
  void state_shown(LedState state, std::int64_t now_ms) override { states_.push_back({now_ms, state}); }
  std::string describe() const override { return "fake"; }

  const std::vector<Change>& timeline() const noexcept { return timeline_; }
  const std::vector<Shown>& states() const noexcept { return states_; }
  std::vector<LedState> state_sequence() const;
  // The levels the lines had at t_ms (all dark before the first set()).
  LedLevels levels_at(std::int64_t t_ms) const noexcept;
  // Makes the next set() fail with `e` (and not record), as a chip that went away would.
  void fail_next_set(Error e) { fail_next_ = std::move(e); }
  void clear() noexcept;

 private:
  std::vector<Change> timeline_;
  std::vector<Shown> states_;
  std::optional<Error> fail_next_;
};

}  // namespace fm
