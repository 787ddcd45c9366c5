// The status LEDs' hardware, behind one small interface (STYLE G11, G12).
//
// Why set(levels) and not show(pattern): blinking needs time, and the daemon's time is its
// event loop's TimerFd (issue 17: no sleeping threads). If each driver interpreted patterns,
// each would need its own timer; instead one pure LedController (led_controller.h) owns the
// pattern and the clock it is given, and a driver only writes lit/dark per LED when the
// controller says they change: GpiodLeds's set() is one ioctl on the line request it holds for
// life, the fake records exactly what the lines did, and every rhythm is tested once, in the
// controller. state_shown() tells a driver which state is on display, for those that report
// states rather than levels (the log backend, the fake's state timeline).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>

#include "algo/core/result.h"
#include "drivers/leds/led_pattern.h"
#include "drivers/leds/led_table.h"

namespace fm {

class StatusLeds {
 public:
  virtual ~StatusLeds() = default;
  // Lights the LEDs as `levels` says (logical: lit = light). now_ms: the controller's clock
  // (the daemon's CLOCK_MONOTONIC in ms), for recorders; hardware ignores it. Called only when
  // some level changes. Errors: the hardware refused (kIo: the chip went away); one line.
  [[nodiscard]] virtual Status set(const LedLevels& levels, std::int64_t now_ms) = 0;
  // The controller now shows `state` (its pattern starts at now_ms). Default: nothing.
  virtual void state_shown(LedState state, std::int64_t now_ms) {
    (void)state;
    (void)now_ms;
  }
  // One line for status and the start-up log: "gpiod gpiochip0 [pinctrl-bcm2711]
  // green:17,amber:27,red:!22", "none", "log".
  virtual std::string describe() const = 0;
};

// Where the log backend writes its lines (the daemon passes its logger; no trailing newline).
using LedLogSink = std::function<void(std::string_view line)>;

// No LEDs: set() and state_shown() do nothing (also the degraded mode: a board whose chip
// could not be opened runs on without LEDs).
std::unique_ptr<StatusLeds> make_none_leds();

// Logs each state shown, one line: "leds: processing (captured: wait while it computes)",
// never the individual blinks. sink: non-empty.
std::unique_ptr<StatusLeds> make_log_leds(LedLogSink sink);

}  // namespace fm
