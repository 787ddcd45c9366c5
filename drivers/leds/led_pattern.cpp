#include "drivers/leds/led_pattern.h"

#include <algorithm>

namespace fm {
namespace {

// Position inside the period, in [0, period).
std::int64_t cycle_pos(const LedWave& w, std::int64_t elapsed_ms) noexcept {
  const std::int64_t x = (elapsed_ms - w.phase_ms) % w.period_ms;
  return x < 0 ? x + w.period_ms : x;
}

}  // namespace

const char* led_role_name(LedRole role) noexcept {
  switch (role) {
    case LedRole::kGreen: return "green";
    case LedRole::kAmber: return "amber";
    case LedRole::kRed: return "red";
  }
  return "?";
}

std::string to_string(const LedLevels& levels) {
  static constexpr std::array<char, kNumLedRoles> kLetters = {'G', 'A', 'R'};
  std::string s(kNumLedRoles, '.');
  for (std::size_t i = 0; i < kNumLedRoles; ++i) {
    if (levels.lit[i]) s[i] = kLetters[i];
  }
  return s;
}

bool is_valid(const LedPattern& p) noexcept {
  return std::all_of(p.wave.begin(), p.wave.end(), [](const LedWave& w) {
    return w.mode != LedMode::kBlink ||
           (w.on_ms > 0 && w.on_ms < w.period_ms && w.phase_ms >= 0 && w.phase_ms < w.period_ms);
  });
}

bool lit_at(const LedWave& w, std::int64_t elapsed_ms) noexcept {
  switch (w.mode) {
    case LedMode::kOff: return false;
    case LedMode::kOn: return true;
    case LedMode::kBlink: return cycle_pos(w, elapsed_ms) < w.on_ms;
  }
  return false;
}

LedLevels levels_at(const LedPattern& p, std::int64_t elapsed_ms) noexcept {
  LedLevels l;
  for (std::size_t i = 0; i < kNumLedRoles; ++i) l.lit[i] = lit_at(p.wave[i], elapsed_ms);
  return l;
}

std::optional<std::int64_t> next_change(const LedPattern& p, std::int64_t elapsed_ms) noexcept {
  std::optional<std::int64_t> next;
  for (const LedWave& w : p.wave) {
    if (w.mode != LedMode::kBlink) continue;
    const std::int64_t x = cycle_pos(w, elapsed_ms);
    const std::int64_t t = elapsed_ms + (x < w.on_ms ? w.on_ms - x : w.period_ms - x);
    if (!next || t < *next) next = t;
  }
  return next;
}

std::string describe(const LedPattern& p) {
  std::string s;
  for (LedRole r : kLedRoles) {
    const LedWave& w = p[r];
    if (!s.empty()) s += ", ";
    s += led_role_name(r);
    switch (w.mode) {
      case LedMode::kOff: s += " off"; break;
      case LedMode::kOn: s += " on"; break;
      case LedMode::kBlink:
        s += " blinks " + std::to_string(w.on_ms) + " ms every " + std::to_string(w.period_ms) + " ms";
        if (w.phase_ms != 0) s += " from +" + std::to_string(w.phase_ms) + " ms";
        break;
    }
  }
  return s;
}

}  // namespace fm
