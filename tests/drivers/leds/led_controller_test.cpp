// LedController on the fake: the levels over time of every pattern, the outcome flashes timing
// out, what cuts them short, late timers, repeated states, and the degraded mode.
#include "drivers/leds/led_controller.h"

#include <gtest/gtest.h>

#include "drivers/leds/fake_leds.h"
#include "tests/drivers/leds/led_test_support.h"

namespace fm {
namespace {

using test::run_timer;
using test::show_ok;

LedLevels lv(const char* s) {  // "G.R" -> levels
  LedLevels l;
  for (std::size_t i = 0; i < kNumLedRoles; ++i) l.lit[i] = s[i] != '.';
  return l;
}

// The fake's lines at every ms of [from, to) equal `want(t)`.
template <typename Want>
void expect_lines(const FakeLeds& fake, std::int64_t from, std::int64_t to, Want want, const char* what) {
  for (std::int64_t t = from; t < to; ++t) {
    const LedLevels got = fake.levels_at(t);
    const LedLevels expected = want(t);
    if (got != expected) {
      ADD_FAILURE() << what << " at " << t << " ms: lines " << to_string(got) << ", want " << to_string(expected);
      return;
    }
  }
}

TEST(LedController, NothingIsWrittenBeforeTheFirstShow) {
  FakeLeds fake;
  LedController c(fake);
  auto r = c.tick(100);
  ASSERT_TRUE(r.ok());
  EXPECT_FALSE(r->next_ms.has_value());
  EXPECT_TRUE(fake.timeline().empty());
  EXPECT_FALSE(c.shown().has_value());
}

TEST(LedController, EveryStateShowsItsTablePatternOverTime) {
  // Each state alone for 13 s, the timer at the times the controller asks for: the lines are,
  // at every millisecond, what the table's pattern says (an outcome: then idle's).
  for (const LedStateLook& row : led_table()) {
    FakeLeds fake;
    LedController c(fake);
    const std::int64_t t0 = 1000;
    auto next = show_ok(c, row.state, t0);
    run_timer(c, next, t0 + 13000);
    const std::int64_t end = row.hold_ms > 0 ? t0 + row.hold_ms : t0 + 13000;
    expect_lines(fake, t0, end, [&](std::int64_t t) { return levels_at(row.pattern, t - t0); }, row.name);
    if (row.hold_ms > 0) {
      expect_lines(fake, end, t0 + 13000,
                   [&](std::int64_t t) { return levels_at(led_look(LedState::kIdle).pattern, t - end); }, row.name);
      EXPECT_EQ(c.shown(), LedState::kIdle) << row.name;
    } else {
      EXPECT_EQ(c.shown(), row.state) << row.name;
    }
    // Only changes are written.
    for (std::size_t i = 1; i < fake.timeline().size(); ++i) {
      EXPECT_NE(fake.timeline()[i].levels, fake.timeline()[i - 1].levels) << row.name << " entry " << i;
    }
  }
}

TEST(LedController, SteadyPatternsNeedNoTimer) {
  FakeLeds fake;
  LedController c(fake);
  EXPECT_FALSE(show_ok(c, LedState::kScanning, 0).has_value());
  EXPECT_FALSE(show_ok(c, LedState::kSensorMissing, 10).has_value());
  ASSERT_EQ(fake.timeline().size(), 2u);
  EXPECT_EQ(fake.timeline()[0].levels, lv("G.."));
  EXPECT_EQ(fake.timeline()[1].levels, lv("..R"));
  EXPECT_EQ(fake.timeline()[1].t_ms, 10);
}

TEST(LedController, SlowBlinkEdgesAtTheTimesItAsksFor) {
  FakeLeds fake;
  LedController c(fake);
  auto next = show_ok(c, LedState::kWaitingForFace, 0);  // green 500 on / 500 off
  std::vector<std::int64_t> asked;
  for (int k = 0; k < 6 && next; ++k) {
    asked.push_back(*next);
    auto r = c.tick(*next);
    ASSERT_TRUE(r.ok());
    next = r->next_ms;
  }
  EXPECT_EQ(asked, (std::vector<std::int64_t>{500, 1000, 1500, 2000, 2500, 3000}));
  ASSERT_EQ(fake.timeline().size(), 7u);
  for (std::size_t i = 0; i < fake.timeline().size(); ++i) {
    EXPECT_EQ(fake.timeline()[i].t_ms, static_cast<std::int64_t>(i) * 500);
    EXPECT_EQ(fake.timeline()[i].levels, i % 2 == 0 ? lv("G..") : lv("..."));
  }
}

TEST(LedController, ALateTimerDoesNotShiftTheRhythm) {
  FakeLeds fake;
  LedController c(fake);
  (void)show_ok(c, LedState::kTooClose, 0);  // amber 200 on / 200 off
  auto r = c.tick(230);                        // 30 ms late
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(fake.levels_at(230), lv("..."));
  EXPECT_EQ(r->next_ms, 400);                  // the next edge where it belongs
  r = c.tick(1210);                            // very late: skipped edges are not replayed
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(c.levels(), lv(".A."));            // 1210 = 3 periods + 10 ms: lit
  EXPECT_EQ(r->next_ms, 1400);
}

TEST(LedController, RepeatingTheShownStateChangesNothing) {
  FakeLeds fake;
  LedController c(fake);
  (void)show_ok(c, LedState::kTooFar, 0);
  auto n = show_ok(c, LedState::kTooFar, 700);  // e.g. every frame: the rhythm does not restart
  EXPECT_EQ(n, 1000);
  EXPECT_EQ(fake.states().size(), 1u);
  EXPECT_EQ(c.levels(), lv("..."));  // 700 ms into the 1 s blink: dark, as before
}

TEST(LedController, DoneFlashesSevenTimesThenIdle) {
  // 200 ms dark, 7 flashes 200 ms on / 200 ms off, 3 s in all.
  FakeLeds fake;
  LedController c(fake);
  (void)show_ok(c, LedState::kProcessing, 0);
  // The scan ends at 5000: the daemon shows the outcome and goes idle in the same handler.
  (void)show_ok(c, LedState::kDone, 5000);
  auto next = show_ok(c, LedState::kIdle, 5000);
  EXPECT_EQ(c.shown(), LedState::kDone);
  EXPECT_EQ(c.base(), LedState::kIdle);
  run_timer(c, next, 20000, /*late_ms=*/7);
  // Green flashes between 5000 and 8000, counted on the lines.
  int flashes = 0;
  bool was_lit = false;
  for (std::int64_t t = 5000; t < 8000; ++t) {
    const bool lit = fake.levels_at(t)[LedRole::kGreen];
    if (lit && !was_lit) ++flashes;
    was_lit = lit;
  }
  EXPECT_EQ(flashes, 7);
  ASSERT_GE(fake.states().size(), 3u);
  EXPECT_EQ(fake.states()[1].state, LedState::kDone);
  EXPECT_EQ(fake.states()[1].t_ms, 5000);
  EXPECT_EQ(fake.states()[2].state, LedState::kIdle);
  EXPECT_EQ(fake.states()[2].t_ms, 8000);  // on time, although each tick came 7 ms late
  EXPECT_EQ(c.shown(), LedState::kIdle);
}

TEST(LedController, ShowingTheOutcomeAfterIdleWorksTheSame) {
  FakeLeds fake;
  LedController c(fake);
  (void)show_ok(c, LedState::kProcessing, 0);
  (void)show_ok(c, LedState::kIdle, 5000);
  auto next = show_ok(c, LedState::kNotTrusted, 5000);
  EXPECT_EQ(next, 5500);
  run_timer(c, next, 11500);
  EXPECT_EQ(fake.state_sequence(),
            (std::vector<LedState>{LedState::kProcessing, LedState::kIdle, LedState::kNotTrusted, LedState::kIdle}));
  EXPECT_EQ(fake.states().back().t_ms, 11500);
}

TEST(LedController, ANewScanCutsAnOutcomeShort) {
  FakeLeds fake;
  LedController c(fake);
  (void)show_ok(c, LedState::kError, 0);
  (void)show_ok(c, LedState::kIdle, 0);
  auto next = show_ok(c, LedState::kWaitingForFace, 1234);
  EXPECT_EQ(c.shown(), LedState::kWaitingForFace);
  EXPECT_EQ(next, 1234 + 500);
  EXPECT_EQ(fake.levels_at(1234), lv("G.."));
}

TEST(LedController, SensorMissingWaitsForTheOutcomeToEnd) {
  FakeLeds fake;
  LedController c(fake);
  (void)show_ok(c, LedState::kDone, 0);
  auto next = show_ok(c, LedState::kSensorMissing, 100);
  EXPECT_EQ(c.shown(), LedState::kDone);
  next = run_timer(c, next, 10000);
  EXPECT_FALSE(next.has_value());  // steady red: no timer
  EXPECT_EQ(c.shown(), LedState::kSensorMissing);
  EXPECT_EQ(fake.states().back().t_ms, led_look(LedState::kDone).hold_ms);
  EXPECT_EQ(fake.levels_at(9999), lv("..R"));
}

TEST(LedController, AnOutcomeShownAgainStartsAgain) {
  FakeLeds fake;
  LedController c(fake);
  (void)show_ok(c, LedState::kDone, 0);
  auto next = show_ok(c, LedState::kDone, 2000);
  next = run_timer(c, next, 4999);
  EXPECT_EQ(c.shown(), LedState::kDone);  // 2000 + 3000 = 5000
  EXPECT_EQ(next, 5000);
  run_timer(c, next, 5000);
  EXPECT_EQ(c.shown(), LedState::kIdle);
}

TEST(LedController, AHardwareFailureIsReportedOnceThenDegraded) {
  FakeLeds fake;
  LedController c(fake);
  auto next = show_ok(c, LedState::kWaitingForFace, 0);
  fake.fail_next_set(make_error(ErrorCode::kIo, "leds: gpiochip0: setting the lines failed: No such device"));
  auto r = c.tick(*next);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message, "leds: gpiochip0: setting the lines failed: No such device");
  ASSERT_TRUE(c.fault().has_value());
  // From now on: no writes, no ticks, no errors; the state is still followed (for status).
  const std::size_t writes = fake.timeline().size();
  auto r2 = c.show(LedState::kScanning, 600);
  ASSERT_TRUE(r2.ok());
  EXPECT_FALSE(r2->next_ms.has_value());
  auto r3 = c.tick(700);
  ASSERT_TRUE(r3.ok());
  EXPECT_FALSE(r3->next_ms.has_value());
  EXPECT_EQ(fake.timeline().size(), writes);
  EXPECT_EQ(c.shown(), LedState::kScanning);
}

TEST(LedController, TheLogBackendLogsStatesNotBlinks) {
  std::vector<std::string> lines;
  auto leds = make_log_leds([&](std::string_view l) { lines.emplace_back(l); });
  LedController c(*leds);
  auto next = show_ok(c, LedState::kWaitingForFace, 0);
  run_timer(c, next, 5000);
  (void)show_ok(c, LedState::kScanning, 5000);
  EXPECT_EQ(lines, (std::vector<std::string>{"leds: waiting_for_face (step in front of the sensor and face it)",
                                             "leds: scanning (face seen, scanning: turn your head slowly)"}));
  EXPECT_EQ(leds->describe(), "log");
  EXPECT_EQ(make_none_leds()->describe(), "none");
}

}  // namespace
}  // namespace fm
