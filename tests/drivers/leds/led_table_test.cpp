// The state -> pattern table: complete, valid, and readable by a person, a colour-blind person
// included (what differs between two states is where or how an LED blinks, never only its
// colour), on the three-LED board it is designed for.
#include "drivers/leds/led_table.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <set>
#include <string>
#include <vector>

namespace fm {
namespace {

constexpr std::int64_t kCycleMs = 6000;  // a multiple of every period in the table (3000, 1200, 1000, 400)
constexpr std::int64_t kStepMs = 50;     // every time in the table is a multiple of it
constexpr std::int64_t kSamples = kCycleMs / kStepMs;

// What a person sees over one cycle, LED position by LED position, without colour: one
// "lit" bit per position and sample.
using View = std::vector<LedLevels>;
View view_of(const LedPattern& p) {
  View v;
  for (std::int64_t k = 0; k < kSamples; ++k) v.push_back(levels_at(p, k * kStepMs));
  return v;
}
// A person cannot tell when a pattern started: two views that are the same up to a shift in
// time look the same.
bool same_up_to_shift(const View& a, const View& b) {
  for (std::int64_t s = 0; s < kSamples; ++s) {
    bool same = true;
    for (std::int64_t k = 0; k < kSamples && same; ++k) same = a[static_cast<std::size_t>(k)] == b[static_cast<std::size_t>((k + s) % kSamples)];
    if (same) return true;
  }
  return false;
}
// On a single LED (a single RGB LED without its colour): lit if any role is.
View single_led(const View& v) {
  View out;
  for (const LedLevels& l : v) {
    LedLevels u;
    u[LedRole::kGreen] = l[LedRole::kGreen] || l[LedRole::kAmber] || l[LedRole::kRed];
    out.push_back(u);
  }
  return out;
}

TEST(LedTable, EveryStateHasARowInOrderWithAUniqueName) {
  const auto& table = led_table();
  ASSERT_EQ(table.size(), kNumLedStates);
  std::set<std::string> names;
  for (std::size_t i = 0; i < table.size(); ++i) {
    const LedState s = static_cast<LedState>(i);
    EXPECT_EQ(table[i].state, s);
    EXPECT_EQ(&led_look(s), &table[i]);
    EXPECT_TRUE(names.insert(table[i].name).second) << table[i].name;
    EXPECT_EQ(parse_led_state(table[i].name), s);
    EXPECT_GT(std::string(table[i].meaning).size(), 5u);
  }
  EXPECT_FALSE(parse_led_state("capturing").has_value());
  EXPECT_FALSE(parse_led_state("").has_value());
}

TEST(LedTable, PatternsAreValidAndNoStateIsDark) {
  // All dark means facemorphd is not running (or the board has no power): no state may look so.
  for (const LedStateLook& row : led_table()) {
    EXPECT_TRUE(is_valid(row.pattern)) << row.name;
    const View v = view_of(row.pattern);
    EXPECT_TRUE(std::any_of(v.begin(), v.end(), [](const LedLevels& l) { return l != LedLevels{}; })) << row.name;
  }
}

TEST(LedTable, EveryTwoStatesDifferInWhereOrHowTheLedsLightNotOnlyInColour) {
  // The view has no colour in it, only LED positions and time: two rows that differ in it are
  // told apart by a colour-blind person as well (the three LEDs are mounted in a row).
  const auto& table = led_table();
  for (std::size_t a = 0; a < table.size(); ++a) {
    for (std::size_t b = a + 1; b < table.size(); ++b) {
      EXPECT_FALSE(same_up_to_shift(view_of(table[a].pattern), view_of(table[b].pattern)))
          << table[a].name << " and " << table[b].name << " look the same";
    }
  }
}

TEST(LedTable, OnOneLedAloneOnlyTheseStatesShareARhythm) {
  // A single RGB LED loses the positions: then these groups differ by colour only (README,
  // "Status LEDs"); this pins the README's list. Idle is the one state whose rhythm is its own.
  const auto& table = led_table();
  std::vector<std::set<std::string>> groups;
  std::vector<View> group_views;
  for (const LedStateLook& row : table) {
    const View v = single_led(view_of(row.pattern));
    auto it = std::find_if(group_views.begin(), group_views.end(), [&](const View& g) { return same_up_to_shift(g, v); });
    if (it == group_views.end()) {
      group_views.push_back(v);
      groups.push_back({row.name});
    } else {
      groups[static_cast<std::size_t>(it - group_views.begin())].insert(row.name);
    }
  }
  const std::vector<std::set<std::string>> want = {
      {"idle"},
      {"waiting_for_face", "too_far", "not_trusted"},                                        // slow blink
      {"scanning", "hold_still", "face_not_in_view", "processing", "sensor_missing"},          // always lit
      {"too_close", "done", "error"},                                                        // fast blink
  };
  EXPECT_EQ(groups, want);
}

TEST(LedTable, BlinksAreSlowEnoughAndLongEnoughToRead) {
  for (const LedStateLook& row : led_table()) {
    for (LedRole r : kLedRoles) {
      const LedWave& w = row.pattern[r];
      if (w.mode != LedMode::kBlink) continue;
      // WCAG 2.3.1: no more than three flashes in any one second.
      EXPECT_GE(w.period_ms * 3, 1000) << row.name << " " << led_role_name(r);
      EXPECT_GE(w.on_ms, 200) << row.name << " " << led_role_name(r);
      EXPECT_GE(w.period_ms - w.on_ms, 200) << row.name << " " << led_role_name(r);
    }
  }
}

TEST(LedTable, OutcomesAreDoneNotTrustedAndErrorAndEndDark) {
  const std::set<LedState> outcomes = {LedState::kDone, LedState::kNotTrusted, LedState::kError};
  for (const LedStateLook& row : led_table()) {
    EXPECT_EQ(row.hold_ms > 0, outcomes.contains(row.state)) << row.name;
    if (row.hold_ms == 0) continue;
    EXPECT_FALSE(row.ends_outcome) << row.name;
    // Dark at both ends: no flash merges with a light of the state before or after.
    EXPECT_EQ(levels_at(row.pattern, 0), LedLevels{}) << row.name;
    EXPECT_EQ(levels_at(row.pattern, row.hold_ms - 1), LedLevels{}) << row.name;
    EXPECT_GE(row.hold_ms, 2000) << row.name;  // long enough to notice
  }
  EXPECT_LE(led_look(LedState::kDone).hold_ms, 3000);  // a short flash
}

TEST(LedTable, ScanStatesCutAnOutcomeShortIdleAndSensorMissingWait) {
  const std::set<LedState> scan = {LedState::kWaitingForFace, LedState::kScanning, LedState::kHoldStill,
                                   LedState::kTooFar,         LedState::kTooClose, LedState::kFaceNotInView,
                                   LedState::kProcessing};
  for (const LedStateLook& row : led_table()) EXPECT_EQ(row.ends_outcome, scan.contains(row.state)) << row.name;
}

TEST(LedTable, TheGrid) {
  // The design in led_table.h, spelled out: each single-LED state by its LED and rhythm.
  auto only = [](LedState s) {
    const LedPattern& p = led_look(s).pattern;
    std::vector<std::string> lit;
    for (LedRole r : kLedRoles) {
      if (p[r].mode != LedMode::kOff) lit.push_back(led_role_name(r));
    }
    return lit.size() == 1 ? lit[0] : std::string("several");
  };
  auto rhythm = [](LedState s) {
    for (LedRole r : kLedRoles) {
      const LedWave& w = led_look(s).pattern[r];
      if (w.mode == LedMode::kOn) return std::string("steady");
      if (w.mode == LedMode::kBlink) return std::to_string(w.on_ms) + "/" + std::to_string(w.period_ms);
    }
    return std::string("dark");
  };
  const std::map<LedState, std::pair<std::string, std::string>> want = {
      {LedState::kIdle, {"green", "200/3000"}},         {LedState::kWaitingForFace, {"green", "500/1000"}},
      {LedState::kScanning, {"green", "steady"}},       {LedState::kDone, {"green", "200/400"}},
      {LedState::kHoldStill, {"amber", "steady"}},      {LedState::kTooFar, {"amber", "500/1000"}},
      {LedState::kTooClose, {"amber", "200/400"}},      {LedState::kSensorMissing, {"red", "steady"}},
      {LedState::kNotTrusted, {"red", "500/1000"}},     {LedState::kError, {"red", "200/400"}},
      {LedState::kFaceNotInView, {"several", "500/1000"}}, {LedState::kProcessing, {"several", "400/1200"}},
  };
  ASSERT_EQ(want.size(), kNumLedStates);
  for (const auto& [s, lr] : want) {
    EXPECT_EQ(only(s), lr.first) << led_state_name(s);
    EXPECT_EQ(rhythm(s), lr.second) << led_state_name(s);
  }
}

}  // namespace
}  // namespace fm
