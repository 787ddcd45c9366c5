// Whole scans as the daemon drives the LEDs, on the fake: the (t, state) and (t, levels)
// timelines of a stored scan, an untrusted one, a head timeout, a cancel, a failure and a
// sensor lost mid-capture that comes back. DaemonLeds below is the wiring README "Status
// LEDs" gives the daemon (daemon/service.cpp), written against the same calls.
#include <gtest/gtest.h>

#include <optional>
#include <vector>

#include "drivers/leds/capture_hint.h"
#include "drivers/leds/fake_leds.h"
#include "drivers/leds/led_controller.h"

namespace fm {
namespace {

// The daemon's states (daemon/service.h) and scan outcomes (storage::ScanOutcome), mirrored:
// drivers/ does not see the daemon or storage.
enum class Phase : std::uint8_t { kIdle, kWaitingForHead, kCapturing, kProcessing };
enum class Outcome : std::uint8_t { kStored, kRefused, kCancelled, kTimeout, kSensorLost, kFailed };

std::optional<LedState> outcome_led(Outcome o) {
  switch (o) {
    case Outcome::kStored: return LedState::kDone;
    case Outcome::kRefused: return LedState::kNotTrusted;
    case Outcome::kTimeout: return LedState::kNotTrusted;  // no face came: scan again
    case Outcome::kFailed: return LedState::kError;
    case Outcome::kCancelled: return std::nullopt;         // an operator's cancel: straight to idle
    case Outcome::kSensorLost: return std::nullopt;        // sensor_missing is already shown
  }
  return std::nullopt;
}

class DaemonLeds {
 public:
  DaemonLeds() : ctrl_(fake_) {}

  void set_phase(Phase p, std::int64_t t) {
    phase_ = p;
    if (p == Phase::kWaitingForHead) hint_.reset();
    update(t);
  }
  void sensor(bool present, std::int64_t t) {
    sensor_present_ = present;
    update(t);
  }
  // Every frame while capturing: the pose stage's distance (nullopt: no face).
  void frame(std::optional<double> distance_m, std::int64_t t) {
    hint_.update(CaptureView{distance_m, false}, t);
    update(t);
  }
  void scan_finished(Outcome o, std::int64_t t) {
    advance_to(t);
    if (const auto s = outcome_led(o)) apply(ctrl_.show(*s, t));
    set_phase(Phase::kIdle, t);
  }
  // The loop until t: the TimerFd fires at the times asked for.
  void advance_to(std::int64_t t) {
    while (next_ && *next_ <= t) apply(ctrl_.tick(*next_));
  }
  const FakeLeds& fake() const { return fake_; }

 private:
  LedState base() const {
    if (!sensor_present_) return LedState::kSensorMissing;
    switch (phase_) {
      case Phase::kIdle: return LedState::kIdle;
      case Phase::kWaitingForHead: return LedState::kWaitingForFace;
      case Phase::kCapturing: return hint_.shown();
      case Phase::kProcessing: return LedState::kProcessing;
    }
    return LedState::kIdle;
  }
  void update(std::int64_t t) {
    advance_to(t);
    apply(ctrl_.show(base(), t));
  }
  void apply(Result<LedTick> r) {
    ASSERT_TRUE(r.ok()) << r.error().message;
    next_ = r->next_ms;
  }

  FakeLeds fake_;
  LedController ctrl_;
  CaptureHint hint_;
  Phase phase_ = Phase::kIdle;
  bool sensor_present_ = true;
  std::optional<std::int64_t> next_;
};

struct At {
  std::int64_t t_ms;
  LedState state;
  friend bool operator==(const At&, const At&) = default;
};
std::vector<At> states(const FakeLeds& f) {
  std::vector<At> v;
  for (const auto& s : f.states()) v.push_back({s.t_ms, s.state});
  return v;
}
void PrintTo(const At& a, std::ostream* os) { *os << "{" << a.t_ms << ", " << led_state_name(a.state) << "}"; }

int rising_edges(const FakeLeds& f, LedRole r, std::int64_t from, std::int64_t to) {
  int n = 0;
  bool was = f.levels_at(from - 1)[r];
  for (std::int64_t t = from; t < to; ++t) {
    const bool now = f.levels_at(t)[r];
    if (now && !was) ++n;
    was = now;
  }
  return n;
}

// A capture of 150 frames at 30 Hz from `t0`; distance by time.
template <typename Distance>
std::int64_t capture(DaemonLeds& d, std::int64_t t0, Distance distance_at) {
  std::int64_t t = t0;
  for (int k = 0; k < 150; ++k) {
    t = t0 + k * 100 / 3;
    d.frame(distance_at(t), t);
  }
  return t;
}

TEST(LedScanTimeline, AStoredScan) {
  DaemonLeds d;
  d.set_phase(Phase::kIdle, 0);
  d.set_phase(Phase::kWaitingForHead, 1000);                 // scan.start
  d.set_phase(Phase::kCapturing, 4000);                      // the first frame fused
  capture(d, 4000, [](std::int64_t t) { return t >= 5000 && t < 6000 ? 0.55 : 0.8; });  // leans in for 1 s
  d.set_phase(Phase::kProcessing, 9000);                     // capture complete
  d.scan_finished(Outcome::kStored, 10200);
  d.advance_to(16500);

  // too_close shows once it held 300 ms (the first frame at or after 5300), scanning again
  // 300 ms after the head is back (frames are 33.3 ms apart).
  const auto got = states(d.fake());
  ASSERT_EQ(got.size(), 8u);
  EXPECT_EQ(got[0], (At{0, LedState::kIdle}));
  EXPECT_EQ(got[1], (At{1000, LedState::kWaitingForFace}));
  EXPECT_EQ(got[2], (At{4000, LedState::kScanning}));
  EXPECT_EQ(got[3].state, LedState::kTooClose);
  EXPECT_GE(got[3].t_ms, 5300);
  EXPECT_LT(got[3].t_ms, 5340);
  EXPECT_EQ(got[4].state, LedState::kScanning);
  EXPECT_GE(got[4].t_ms, 6300);
  EXPECT_LT(got[4].t_ms, 6340);
  EXPECT_EQ(got[5], (At{9000, LedState::kProcessing}));
  EXPECT_EQ(got[6], (At{10200, LedState::kDone}));
  EXPECT_EQ(got[7], (At{13200, LedState::kIdle}));

  const FakeLeds& f = d.fake();
  EXPECT_EQ(to_string(f.levels_at(1200)), "G..");   // waiting: 1 Hz green
  EXPECT_EQ(to_string(f.levels_at(1700)), "...");
  EXPECT_EQ(to_string(f.levels_at(4900)), "G..");   // scanning: steady green
  EXPECT_EQ(rising_edges(f, LedRole::kGreen, 4001, got[3].t_ms), 0);  // steady
  EXPECT_EQ(to_string(f.levels_at(got[3].t_ms)), ".A.");  // too close: fast amber
  EXPECT_EQ(to_string(f.levels_at(got[3].t_ms + 250)), "...");
  EXPECT_EQ(to_string(f.levels_at(9100)), "G..");   // processing: the three in turn
  EXPECT_EQ(to_string(f.levels_at(9500)), ".A.");
  EXPECT_EQ(to_string(f.levels_at(9900)), "..R");
  EXPECT_EQ(to_string(f.levels_at(10300)), "...");  // done: dark, then 7 green flashes, dark
  EXPECT_EQ(rising_edges(f, LedRole::kGreen, 10200, 13200), 7);
  EXPECT_EQ(rising_edges(f, LedRole::kRed, 10200, 16500), 0);
  EXPECT_EQ(to_string(f.levels_at(13100)), "...");
  EXPECT_EQ(to_string(f.levels_at(13300)), "G..");  // idle blips every 3 s
  EXPECT_EQ(to_string(f.levels_at(13500)), "...");
  EXPECT_EQ(rising_edges(f, LedRole::kGreen, 13200, 16500), 2);
}

TEST(LedScanTimeline, AnUntrustedScanAsksToScanAgain) {
  DaemonLeds d;
  d.set_phase(Phase::kIdle, 0);
  d.set_phase(Phase::kWaitingForHead, 1000);
  d.set_phase(Phase::kCapturing, 2000);
  capture(d, 2000, [](std::int64_t) { return 0.8; });
  d.set_phase(Phase::kProcessing, 7000);
  d.scan_finished(Outcome::kRefused, 8000);
  d.advance_to(15000);
  const std::vector<At> want = {{0, LedState::kIdle},          {1000, LedState::kWaitingForFace},
                                {2000, LedState::kScanning},   {7000, LedState::kProcessing},
                                {8000, LedState::kNotTrusted}, {14500, LedState::kIdle}};
  EXPECT_EQ(states(d.fake()), want);
  // Processing ended on its red slot: the outcome's dark start separates the first flash.
  EXPECT_EQ(to_string(d.fake().levels_at(7999)), "..R");
  EXPECT_EQ(to_string(d.fake().levels_at(8000)), "...");
  EXPECT_EQ(rising_edges(d.fake(), LedRole::kRed, 8000, 14500), 6);
  EXPECT_EQ(to_string(d.fake().levels_at(14400)), "...");  // it ends dark before idle's blip
}

TEST(LedScanTimeline, TheSensorLostMidCaptureAndBack) {
  DaemonLeds d;
  d.set_phase(Phase::kIdle, 0);
  d.set_phase(Phase::kWaitingForHead, 1000);
  d.set_phase(Phase::kCapturing, 2000);
  capture(d, 2000, [](std::int64_t t) { return t < 4000 ? std::optional<double>(0.8) : std::nullopt; });
  // The capture above saw no face after 4000 (face_not_in_view); then the sensor fails at 7000.
  d.sensor(false, 7000);
  d.set_phase(Phase::kProcessing, 7000);  // the worker winds the scan down
  d.scan_finished(Outcome::kSensorLost, 7100);
  d.advance_to(30000);
  d.sensor(true, 30000);                   // re-opened (hot-plug)
  const std::vector<At> want = {{0, LedState::kIdle},
                                {1000, LedState::kWaitingForFace},
                                {2000, LedState::kScanning},
                                {states(d.fake())[3].t_ms, LedState::kFaceNotInView},
                                {7000, LedState::kSensorMissing},
                                {30000, LedState::kIdle}};
  EXPECT_EQ(states(d.fake()), want);
  EXPECT_GE(want[3].t_ms, 4300);
  EXPECT_EQ(to_string(d.fake().levels_at(20000)), "..R");  // steady red while missing
}

TEST(LedScanTimeline, AHeadTimeoutACancelAndAFailure) {
  DaemonLeds d;
  d.set_phase(Phase::kIdle, 0);
  d.set_phase(Phase::kWaitingForHead, 1000);
  d.set_phase(Phase::kProcessing, 21000);      // head_wait_s: nobody came
  d.scan_finished(Outcome::kTimeout, 21000);
  d.advance_to(28000);
  d.set_phase(Phase::kWaitingForHead, 28000);
  d.set_phase(Phase::kProcessing, 29000);      // scan.cancel
  d.scan_finished(Outcome::kCancelled, 29000);
  d.set_phase(Phase::kWaitingForHead, 30000);
  d.set_phase(Phase::kCapturing, 31000);
  d.set_phase(Phase::kProcessing, 36000);
  d.scan_finished(Outcome::kFailed, 37000);
  d.advance_to(50000);
  const std::vector<At> want = {
      {0, LedState::kIdle},           {1000, LedState::kWaitingForFace},  {21000, LedState::kProcessing},
      {21000, LedState::kNotTrusted}, {27500, LedState::kIdle},           {28000, LedState::kWaitingForFace},
      {29000, LedState::kProcessing}, {29000, LedState::kIdle},           {30000, LedState::kWaitingForFace},
      {31000, LedState::kScanning},   {36000, LedState::kProcessing},     {37000, LedState::kError},
      {47200, LedState::kIdle}};
  EXPECT_EQ(states(d.fake()), want);
  EXPECT_EQ(rising_edges(d.fake(), LedRole::kRed, 37000, 47200), 25);
}

}  // namespace
}  // namespace fm
