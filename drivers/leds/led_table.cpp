#include "drivers/leds/led_table.h"

namespace fm {
namespace {

// The rhythms (STYLE G3: named, not bare numbers in the rows).
constexpr std::int32_t kSlowPeriodMs = 1000;   // 1 Hz, half lit
constexpr std::int32_t kFastPeriodMs = 400;    // 2.5 Hz, half lit (WCAG 2.3.1: at most 3 flashes/s)
constexpr std::int32_t kIdlePeriodMs = 3000;   // idle: a 200 ms blip every 3 s ("alive, ready")
constexpr std::int32_t kBlipMs = 200;
constexpr std::int32_t kRunPeriodMs = 1200;    // processing: each LED 400 ms in turn

constexpr LedWave off() { return {}; }
constexpr LedWave on() { return {.mode = LedMode::kOn}; }
constexpr LedWave slow(std::int32_t phase_ms = 0) {
  return {.mode = LedMode::kBlink, .period_ms = kSlowPeriodMs, .on_ms = kSlowPeriodMs / 2, .phase_ms = phase_ms};
}
constexpr LedWave fast(std::int32_t phase_ms = 0) {
  return {.mode = LedMode::kBlink, .period_ms = kFastPeriodMs, .on_ms = kFastPeriodMs / 2, .phase_ms = phase_ms};
}
constexpr LedWave blip() { return {.mode = LedMode::kBlink, .period_ms = kIdlePeriodMs, .on_ms = kBlipMs}; }
constexpr LedWave run(int slot) {
  return {.mode = LedMode::kBlink, .period_ms = kRunPeriodMs, .on_ms = kRunPeriodMs / 3, .phase_ms = slot * kRunPeriodMs / 3};
}
constexpr LedPattern rgb(LedWave green, LedWave amber, LedWave red) { return LedPattern{{green, amber, red}}; }

// Outcomes start and end on a dark interval (their blink starts half a period late, and they
// last whole flashes plus that half period): their flashes never merge with a light of the
// state before (processing's red, say) or after (the idle blip), so a person sees each one.
constexpr std::int32_t kFastGapMs = kFastPeriodMs / 2;
constexpr std::int32_t kSlowGapMs = kSlowPeriodMs / 2;
constexpr std::int32_t kDoneHoldMs = 7 * kFastPeriodMs + kFastGapMs;         // 7 fast green flashes, 3 s
constexpr std::int32_t kNotTrustedHoldMs = 6 * kSlowPeriodMs + kSlowGapMs;   // 6 slow red flashes, 6.5 s
constexpr std::int32_t kErrorHoldMs = 25 * kFastPeriodMs + kFastGapMs;       // 25 fast red flashes, 10.2 s

// clang-format off
constexpr std::array<LedStateLook, kNumLedStates> kTable = {{
  {LedState::kIdle,           "idle",             rgb(blip(), off(), off()),         0, false,
   "ready; no scan running"},
  {LedState::kWaitingForFace, "waiting_for_face", rgb(slow(), off(), off()),         0, true,
   "step in front of the sensor and face it"},
  {LedState::kScanning,       "scanning",         rgb(on(), off(), off()),           0, true,
   "face seen, scanning: turn your head slowly"},
  {LedState::kHoldStill,      "hold_still",       rgb(off(), on(), off()),           0, true,
   "hold still: moving too fast"},
  {LedState::kTooFar,         "too_far",          rgb(off(), slow(), off()),         0, true,
   "too far: come closer"},
  {LedState::kTooClose,       "too_close",        rgb(off(), fast(), off()),         0, true,
   "too close: move back"},
  {LedState::kFaceNotInView,  "face_not_in_view", rgb(slow(), slow(kSlowPeriodMs / 2), off()), 0, true,
   "face not in view: face the sensor"},
  {LedState::kProcessing,     "processing",       rgb(run(0), run(1), run(2)),       0, true,
   "captured: wait while it computes"},
  {LedState::kDone,           "done",             rgb(fast(kFastGapMs), off(), off()), kDoneHoldMs, false,
   "done: scan stored"},
  {LedState::kNotTrusted,     "not_trusted",      rgb(off(), off(), slow(kSlowGapMs)), kNotTrustedHoldMs, false,
   "scan not usable: scan again"},
  {LedState::kSensorMissing,  "sensor_missing",   rgb(off(), off(), on()),           0, false,
   "sensor missing: the device cannot scan (call staff)"},
  {LedState::kError,          "error",            rgb(off(), off(), fast(kFastGapMs)), kErrorHoldMs, false,
   "scan failed: an internal error (call staff)"},
}};
// clang-format on

constexpr bool rows_in_order() {
  for (std::size_t i = 0; i < kTable.size(); ++i) {
    if (static_cast<std::size_t>(kTable[i].state) != i) return false;
  }
  return true;
}
static_assert(rows_in_order(), "led_table rows must be in LedState order");

}  // namespace

const std::array<LedStateLook, kNumLedStates>& led_table() noexcept { return kTable; }

const LedStateLook& led_look(LedState s) noexcept { return kTable[static_cast<std::size_t>(s)]; }

const char* led_state_name(LedState s) noexcept { return led_look(s).name; }

std::optional<LedState> parse_led_state(std::string_view name) noexcept {
  for (const LedStateLook& row : kTable) {
    if (name == row.name) return row.state;
  }
  return std::nullopt;
}

}  // namespace fm
