// What the status LEDs show, as a pure function of time: per LED off, on, or blinking with a
// period, a lit time (the duty) and a phase. No clock, no I/O: LedController feeds it the time
// the daemon's TimerFd gives, and the tests feed it any time they like.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>

namespace fm {

// The LEDs by the role the state table gives them, not by a board's wiring (led_config.h maps
// each role to one or more GPIO lines; a single RGB LED shows amber as its red and green lines).
// A three-LED board mounts them in this order, top to bottom (or left to right), so that the
// position tells what the colour tells: the table never relies on colour alone.
enum class LedRole : std::uint8_t { kGreen, kAmber, kRed };
inline constexpr std::size_t kNumLedRoles = 3;
inline constexpr std::array<LedRole, kNumLedRoles> kLedRoles = {LedRole::kGreen, LedRole::kAmber, LedRole::kRed};

// "green", "amber", "red".
const char* led_role_name(LedRole role) noexcept;

// Lit or dark per role. Logical levels: true = the LED gives light (active-low wiring is the
// driver's business, never the caller's).
struct LedLevels {
  std::array<bool, kNumLedRoles> lit{};
  bool operator[](LedRole r) const noexcept { return lit[static_cast<std::size_t>(r)]; }
  bool& operator[](LedRole r) noexcept { return lit[static_cast<std::size_t>(r)]; }
  friend bool operator==(const LedLevels&, const LedLevels&) = default;
};

// One letter per role in role order, upper case when lit: "G..", ".A.", "GAR" (logs, test output).
std::string to_string(const LedLevels& levels);

enum class LedMode : std::uint8_t { kOff, kOn, kBlink };

// One LED's waveform. kBlink: lit during [phase_ms, phase_ms + on_ms) of every period_ms
// (modulo period_ms), counted from the moment the pattern started; valid when
// 0 < on_ms < period_ms and 0 <= phase_ms < period_ms (duty = on_ms / period_ms).
// The other modes ignore the three numbers.
struct LedWave {
  LedMode mode = LedMode::kOff;
  std::int32_t period_ms = 0;
  std::int32_t on_ms = 0;
  std::int32_t phase_ms = 0;
  friend bool operator==(const LedWave&, const LedWave&) = default;
};

// What all LEDs do, by role.
struct LedPattern {
  std::array<LedWave, kNumLedRoles> wave{};
  const LedWave& operator[](LedRole r) const noexcept { return wave[static_cast<std::size_t>(r)]; }
  LedWave& operator[](LedRole r) noexcept { return wave[static_cast<std::size_t>(r)]; }
  friend bool operator==(const LedPattern&, const LedPattern&) = default;
};

// Whether every blinking wave of `p` satisfies LedWave's validity condition.
bool is_valid(const LedPattern& p) noexcept;

// Whether the wave is lit `elapsed_ms` (>= 0) after its pattern started. Pre: valid.
bool lit_at(const LedWave& w, std::int64_t elapsed_ms) noexcept;

// The levels of every LED `elapsed_ms` (>= 0) after the pattern started. Pre: is_valid(p).
LedLevels levels_at(const LedPattern& p, std::int64_t elapsed_ms) noexcept;

// The first elapsed time after `elapsed_ms` (strictly later) at which some LED of `p` changes,
// nullopt if none ever does (only kOff and kOn waves). Pre: is_valid(p), elapsed_ms >= 0.
std::optional<std::int64_t> next_change(const LedPattern& p, std::int64_t elapsed_ms) noexcept;

// One line a person (or a log) reads: "green blinks 500 ms every 1000 ms, amber off, red on".
std::string describe(const LedPattern& p);

}  // namespace fm
