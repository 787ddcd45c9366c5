// The states a person in front of the appliance must read from a distance, and the one table
// that says what the LEDs show in each (issue 17 section 4; README "Status LEDs" documents it).
//
// Design: a grid of colour (position) x rhythm, so that no two states differ by colour alone.
// On the three-LED board (green, amber, red, mounted in that order) the position of the lit LED
// carries what its colour carries; the rhythm says the kind of message:
//   steady = "this is how it is", slow blink (1 Hz) = "do something / wait for it",
//   fast blink (2.5 Hz) = "urgent / finished"; a short blip every 3 s = idle; alternating and
//   running patterns for the two states that involve more than one LED.
//             steady           slow blink              fast blink            other
//   green     scanning         waiting for face        done (3 s)            idle: blip every 3 s
//   amber     hold still       too far (come closer)   too close (move back)
//   red       sensor missing   not trusted (6.5 s)     error (10.2 s)
//   two/three LEDs: face not in view = green/amber alternate; processing = green, amber, red run
// Every blink is at most 2.5 flashes a second (below the 3 flashes a second of WCAG 2.3.1) and
// every lit or dark interval lasts at least 200 ms (readable from a distance). The outcomes
// (done, not trusted, error) begin and end dark, so that each of their flashes is seen.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string_view>

#include "drivers/leds/led_pattern.h"

namespace fm {

enum class LedState : std::uint8_t {
  kIdle,            // ready; no scan running
  kWaitingForFace,  // scan.start: step in front of the sensor and face it
  kScanning,        // the face is seen and fused: turn your head slowly
  kHoldStill,       // moving too fast for the tracker
  kTooFar,          // face farther than the far limit (1.0 m): come closer
  kTooClose,        // face nearer than the near limit (0.6 m): move back
  kFaceNotInView,   // capturing, but the face left the view: face the sensor again
  kProcessing,      // capture complete: the worker computes; the person may relax
  kDone,            // outcome: the scan was stored (trusted)
  kNotTrusted,      // outcome: the scan could not be trusted (or no face came): scan again
  kSensorMissing,   // no depth sensor (unplugged, not found): the appliance cannot scan
  kError,           // outcome: the scan failed (an internal error): ask staff
};
inline constexpr std::size_t kNumLedStates = 12;

// One row of the table.
struct LedStateLook {
  LedState state;
  const char* name;      // "idle", "waiting_for_face", ... (logs, status, tests)
  LedPattern pattern;
  // > 0: an outcome, shown for hold_ms over the base state (the one the daemon is in), which
  // shows again afterwards; 0: a base state, shown until the next one.
  std::int32_t hold_ms;
  // A base state that cuts a running outcome short (a new scan starts: the next person must
  // see its states at once); idle and sensor_missing wait for the outcome to end.
  bool ends_outcome;
  const char* meaning;   // what the person reads (README, the log backend)
};

// The table, indexed by LedState (row i describes LedState i). Static, no allocation.
const std::array<LedStateLook, kNumLedStates>& led_table() noexcept;
const LedStateLook& led_look(LedState s) noexcept;
const char* led_state_name(LedState s) noexcept;
std::optional<LedState> parse_led_state(std::string_view name) noexcept;

}  // namespace fm
