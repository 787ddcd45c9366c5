// The OpenNI2 source against OpenNI2 itself (Debian's libopenni2 2.2 and its drivers): the
// DummyDevice (a 320x240 millimetre depth stream, URI "Dummy") through the live ring, and .oni
// recordings that this test writes with OpenNI2's own Recorder from the Dummy stream and plays
// back through the OniFile driver. No real sensor is needed; a machine with one plugged in only
// changes what "the first device" means (that case is skipped then).
#include "drivers/depth/openni2_source.h"

#include <OpenNI.h>
#include <poll.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "tests/support/oni_recording.h"

namespace fm {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

constexpr double kPi = 3.14159265358979323846;
using test::kDummyH;
using test::kDummyPeriodUs;
using test::kDummyW;
using test::Original;
using test::inspect_oni;
using test::record_dummy;

fs::path temp_path(const std::string& name) {
  return fs::path(::testing::TempDir()) / ("fm_oni_" + name + "_" + std::to_string(::getpid()));
}

OpenNi2Config device(const std::string& uri, int ring_slots = 4) {
  OpenNi2Config c;
  c.uri = uri;
  c.ring_slots = ring_slots;
  return c;
}
OpenNi2Config oni_file(const fs::path& file, bool paced = false) {
  OpenNi2Config c;
  c.oni_file = file;
  c.oni_paced = paced;
  return c;
}

bool wait_readable(int fd, int timeout_ms) {
  pollfd p{fd, POLLIN, 0};
  return ::poll(&p, 1, timeout_ms) == 1;
}

// Reads frames from a live source until `want` arrived or the deadline passed.
std::vector<FrameMeta> read_live(DepthSource& src, int want, std::vector<std::uint16_t>& raw, double deadline_s = 5.0) {
  std::vector<FrameMeta> got;
  const auto end = Clock::now() + std::chrono::duration<double>(deadline_s);
  while (static_cast<int>(got.size()) < want && Clock::now() < end) {
    if (!wait_readable(src.poll_fd(), 200)) continue;
    auto m = src.read(raw);
    EXPECT_TRUE(m.ok()) << m.error().message;
    if (!m.ok()) break;
    if (m->has_value()) got.push_back(**m);
  }
  return got;
}

// Reads a recording to its end: the frames it gave, or -1 after a read failed (reported).
int read_to_end(DepthSource& src, std::vector<std::uint16_t>& raw) {
  for (int got = 0;; ++got) {
    auto m = src.read(raw);
    EXPECT_TRUE(m.ok()) << m.error().message;
    if (!m.ok()) return -1;
    if (!m->has_value()) return got;
  }
}

void expect_one_line(const Error& e) {
  EXPECT_EQ(e.message.find('\n'), std::string::npos) << e.message;
  EXPECT_FALSE(e.message.empty());
}

TEST(OpenNi2Source, ChoosesVgaAt30HzElseTheClosestMode) {
  const std::vector<OpenNi2DepthMode> xtion = {{320, 240, 30, true}, {640, 480, 30, true}, {320, 240, 60, true}, {160, 120, 30, true}};
  EXPECT_EQ(choose_openni2_depth_mode(xtion), 1u);
  const std::vector<OpenNi2DepthMode> dummy = {{320, 240, 30, true}};
  EXPECT_EQ(choose_openni2_depth_mode(dummy), 0u);
  // No VGA: the nearest pixel count (640x400 against 320x240), then 30 Hz, then millimetres.
  const std::vector<OpenNi2DepthMode> astra = {{320, 240, 30, true}, {640, 400, 60, true}, {640, 400, 30, false}, {640, 400, 30, true}};
  EXPECT_EQ(choose_openni2_depth_mode(astra), 3u);
  const std::vector<OpenNi2DepthMode> odd = {{322, 240, 30, true}, {0, 0, 30, true}};
  EXPECT_FALSE(choose_openni2_depth_mode(odd).has_value());
}

TEST(OpenNi2Source, LeasesNestAndDevicesCanBeListed) {
  auto a = OpenNi2Lease::acquire();
  ASSERT_TRUE(a.ok()) << a.error().message;
  auto b = OpenNi2Lease::acquire();
  ASSERT_TRUE(b.ok());
  auto list = list_openni2_devices();
  ASSERT_TRUE(list.ok()) << list.error().message;
  for (const OpenNi2DeviceInfo& d : *list) EXPECT_NE(d.uri, "Dummy");  // never listed, only opened by name
}

TEST(OpenNi2Source, TheDummyDepthStreamArrivesThroughTheRing) {
  auto src = make_openni2_source(device("Dummy"));
  ASSERT_TRUE(src.ok()) << src.error().message;
  DepthSource& s = **src;
  const SensorInfo& info = s.info();
  EXPECT_TRUE(s.live());
  EXPECT_GE(s.poll_fd(), 0);
  EXPECT_EQ(info.encoding, DepthEncoding::kMillimetres);
  EXPECT_EQ(info.intrinsics.width, kDummyW);
  EXPECT_EQ(info.intrinsics.height, kDummyH);
  EXPECT_EQ(info.model, "Table Tennis");  // the DummyDevice driver's vendor; it has no name or serial
  EXPECT_EQ(info.source, "Dummy");
  // No field of view from the Dummy: the PS1080's nominal 58 x 45 degrees.
  EXPECT_EQ(info.intrinsics_source, "defaults");
  EXPECT_NEAR(info.intrinsics.fx, 320.0 / (2.0 * std::tan(29.0 * kPi / 180.0)), 1e-9);  // 288.65
  EXPECT_NEAR(info.intrinsics.fy, 240.0 / (2.0 * std::tan(22.5 * kPi / 180.0)), 1e-9);  // 289.71
  EXPECT_DOUBLE_EQ(info.intrinsics.cx, 159.5);
  EXPECT_DOUBLE_EQ(info.intrinsics.cy, 119.5);
  EXPECT_FALSE(info.gravity_cam.has_value());

  std::vector<std::uint16_t> raw(static_cast<std::size_t>(kDummyW * kDummyH));
  const std::vector<FrameMeta> frames = read_live(s, 8, raw);
  ASSERT_EQ(frames.size(), 8u);
  for (std::size_t k = 0; k < frames.size(); ++k) {
    EXPECT_EQ(frames[k].index, static_cast<std::int64_t>(k));
    EXPECT_EQ(frames[k].timestamp % kDummyPeriodUs, 0u) << "the Dummy's own stamps";
    if (k > 0) {
      EXPECT_GT(frames[k].timestamp, frames[k - 1].timestamp);
      EXPECT_GT(frames[k].time_s, frames[k - 1].time_s);
    }
  }
  EXPECT_DOUBLE_EQ(frames[0].time_s, 0.0);
  // The Dummy's picture: its first row at 2000 mm, a small disc near 1000 mm, nothing elsewhere.
  for (int x = 0; x < kDummyW; ++x) ASSERT_EQ(raw[static_cast<std::size_t>(x)], 2000) << "x " << x;
  int disc = 0, empty = 0;
  for (std::size_t i = kDummyW; i < raw.size(); ++i) {
    if (raw[i] == 0) ++empty;
    if (raw[i] > 900 && raw[i] < 1700) ++disc;
  }
  EXPECT_GT(disc, 50);
  EXPECT_GT(empty, kDummyW * (kDummyH - 1) - 400);
  std::vector<std::uint16_t> wrong(10);
  auto bad = s.read(wrong);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().code, ErrorCode::kInvalidArgument);
}

TEST(OpenNi2Source, FramesNotReadAreDroppedAndCounted) {
  auto src = make_openni2_source(device("Dummy", 2));
  ASSERT_TRUE(src.ok()) << src.error().message;
  DepthSource& s = **src;
  const auto end = Clock::now() + std::chrono::seconds(10);
  while (s.frames_dropped() < 5 && Clock::now() < end) std::this_thread::sleep_for(std::chrono::milliseconds(30));
  const std::uint64_t dropped = s.frames_dropped();
  ASSERT_GE(dropped, 5u);
  std::vector<std::uint16_t> raw(static_cast<std::size_t>(kDummyW * kDummyH));
  // Only the two newest wait (a frame may land between the reads: at most one more).
  std::vector<FrameMeta> got;
  for (;;) {
    auto m = s.read(raw);
    ASSERT_TRUE(m.ok()) << m.error().message;
    if (!m->has_value()) break;
    got.push_back(**m);
    if (got.size() > 3) break;
  }
  ASSERT_GE(got.size(), 2u);
  ASSERT_LE(got.size(), 3u);
  EXPECT_GT(got[1].timestamp, got[0].timestamp) << "the newest, in order";
  EXPECT_EQ((got[1].timestamp - got[0].timestamp) % kDummyPeriodUs, 0u);
  EXPECT_GE(s.frames_dropped(), dropped);
}

TEST(OpenNi2Source, ADisconnectedDeviceIsASensorLost) {
  auto src = make_openni2_source(device("Dummy"));
  ASSERT_TRUE(src.ok()) << src.error().message;
  DepthSource& s = **src;
  std::vector<std::uint16_t> raw(static_cast<std::size_t>(kDummyW * kDummyH));
  ASSERT_EQ(read_live(s, 2, raw).size(), 2u);
  // Another device going away is not ours.
  ASSERT_TRUE(testing::openni2_device_disconnected(s, "1d27/0601@2/7"));
  ASSERT_EQ(read_live(s, 2, raw).size(), 2u);
  // Ours: frames already in the ring are still given, then "sensor lost", for good.
  ASSERT_TRUE(testing::openni2_device_disconnected(s, "Dummy"));
  Error lost{ErrorCode::kInvalidArgument, {}};
  bool failed = false;
  for (int k = 0; k < 20 && !failed; ++k) {
    auto m = s.read(raw);
    if (!m.ok()) {
      lost = m.error();
      failed = true;
    }
  }
  ASSERT_TRUE(failed);
  EXPECT_EQ(lost.code, ErrorCode::kIo);
  EXPECT_EQ(lost.message, "sensor lost: OpenNI2 device Dummy was disconnected");
  auto again = s.read(raw);
  ASSERT_FALSE(again.ok());
  EXPECT_EQ(again.error().message, lost.message);
}

TEST(OpenNi2Source, BadUrisAndFilesGiveAOneLineError) {
  auto none = make_openni2_source(device("no-such-device"));
  ASSERT_FALSE(none.ok());
  EXPECT_EQ(none.error().code, ErrorCode::kNotFound);
  EXPECT_NE(none.error().message.find("'no-such-device'"), std::string::npos) << none.error().message;
  expect_one_line(none.error());

  auto missing = make_openni2_source(oni_file(temp_path("missing.oni")));
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.error().code, ErrorCode::kNotFound);
  EXPECT_NE(missing.error().message.find("missing.oni"), std::string::npos) << missing.error().message;
  expect_one_line(missing.error());

  const fs::path text = temp_path("text.oni");
  std::ofstream(text) << "not a recording\n";
  auto junk = make_openni2_source(oni_file(text));
  fs::remove(text);
  ASSERT_FALSE(junk.ok());
  EXPECT_EQ(junk.error().code, ErrorCode::kUnsupported);
  EXPECT_NE(junk.error().message.find("is not an .oni file"), std::string::npos) << junk.error().message;
  expect_one_line(junk.error());

  OpenNi2Config both_cfg = device("Dummy");
  both_cfg.oni_file = text;
  auto both = make_openni2_source(both_cfg);
  ASSERT_FALSE(both.ok());
  EXPECT_EQ(both.error().code, ErrorCode::kInvalidArgument);

  auto list = list_openni2_devices();
  ASSERT_TRUE(list.ok());
  if (!list->empty()) GTEST_SKIP() << "a real OpenNI2 device is plugged in: \"the first device\" opens it";
  auto first = make_openni2_source(device(""));
  ASSERT_FALSE(first.ok());
  EXPECT_EQ(first.error().code, ErrorCode::kNotFound);
  EXPECT_NE(first.error().message.find("found no device"), std::string::npos) << first.error().message;
  expect_one_line(first.error());
}

// ---------------------------------------------------------------------------------------------
struct Recording {
  fs::path as_recorded, playable;
  std::vector<Original> originals;
  int frames = 0;
};

class RemoveRecordings : public ::testing::Environment {
 public:
  void TearDown() override {
    std::error_code ec;
    fs::remove(temp_path("dummy.oni"), ec);
    fs::remove(temp_path("dummy_cropping.oni"), ec);
  }
};
[[maybe_unused]] ::testing::Environment* const kRemoveRecordings = ::testing::AddGlobalTestEnvironment(new RemoveRecordings);

const Recording& dummy_recording() {
  static const Recording rec = [] {
    Recording r;
    r.as_recorded = temp_path("dummy.oni");
    r.playable = temp_path("dummy_cropping.oni");
    r.originals = record_dummy(r.as_recorded, 8);
    r.frames = inspect_oni(r.as_recorded, false).data_records;
    fs::copy_file(r.as_recorded, r.playable, fs::copy_options::overwrite_existing);
    EXPECT_TRUE(inspect_oni(r.playable, true).patched);
    return r;
  }();
  return rec;
}

// What the issue saw: the file opens with its frame count, yet OniFile hands out no frame.
TEST(OpenNi2Source, OniFileDropsEveryFrameOfARecordingWithoutCropping) {
  const Recording& r = dummy_recording();
  ASSERT_GE(r.frames, 6);
  auto lease = OpenNi2Lease::acquire();
  ASSERT_TRUE(lease.ok());
  openni::Device dev;
  ASSERT_EQ(dev.open(r.as_recorded.c_str()), openni::STATUS_OK) << openni::OpenNI::getExtendedError();
  ASSERT_TRUE(dev.isFile());
  ASSERT_EQ(dev.getPlaybackControl()->setRepeatEnabled(false), openni::STATUS_OK);
  openni::VideoStream depth;
  ASSERT_EQ(depth.create(dev, openni::SENSOR_DEPTH), openni::STATUS_OK);
  EXPECT_EQ(dev.getPlaybackControl()->getNumberOfFrames(depth), r.frames);
  OniCropping crop{};
  int size = sizeof crop;
  EXPECT_NE(depth.getProperty(openni::STREAM_PROPERTY_CROPPING, &crop, &size), openni::STATUS_OK);
  ASSERT_EQ(depth.start(), openni::STATUS_OK);
  openni::VideoStream* streams[] = {&depth};
  int ready = -1;
  EXPECT_EQ(openni::OpenNI::waitForAnyStream(streams, 1, &ready, 1500), openni::STATUS_TIME_OUT);
  depth.stop();
  depth.destroy();
  dev.close();
  // Our source says so instead of waiting.
  auto src = make_openni2_source(oni_file(r.as_recorded));
  ASSERT_FALSE(src.ok());
  EXPECT_EQ(src.error().code, ErrorCode::kUnsupported);
  EXPECT_NE(src.error().message.find("no cropping property"), std::string::npos) << src.error().message;
  expect_one_line(src.error());
}

// Plays the recording to its end; returns the frames' metadata and checks their bytes.
std::vector<FrameMeta> play(DepthSource& s, const Recording& r) {
  std::vector<std::uint16_t> raw(static_cast<std::size_t>(kDummyW * kDummyH));
  std::vector<FrameMeta> metas;
  std::uint64_t first_original_ts = 0;
  int checked = 0;
  for (int k = 0; k < r.frames + 5; ++k) {
    auto m = s.read(raw);
    EXPECT_TRUE(m.ok()) << m.error().message;
    if (!m.ok() || !m->has_value()) break;
    metas.push_back(**m);
    // The file's stamps start at 0: map them back to the Dummy's through the first frame's bytes.
    if (metas.size() == 1) {
      for (const Original& o : r.originals) {
        if (o.samples == raw) first_original_ts = o.timestamp;
      }
      EXPECT_NE(first_original_ts, 0u) << "the first frame played is none of the frames recorded";
    }
    const std::uint64_t ts = first_original_ts + (**m).timestamp;
    for (const Original& o : r.originals) {
      if (o.timestamp != ts) continue;
      EXPECT_EQ(o.samples, raw) << "frame " << k << " differs from the one recorded";
      ++checked;
    }
  }
  EXPECT_GE(checked, r.frames - 1) << "frames checked against the originals";
  return metas;
}

TEST(OpenNi2Source, AnOniRecordingPlaysEveryFrameAsFastAsReadThenEnds) {
  const Recording& r = dummy_recording();
  auto src = make_openni2_source(oni_file(r.playable));
  ASSERT_TRUE(src.ok()) << src.error().message;
  DepthSource& s = **src;
  EXPECT_FALSE(s.live());
  EXPECT_EQ(s.poll_fd(), -1);
  EXPECT_EQ(s.info().model, "oni");
  EXPECT_EQ(s.info().source, r.playable.string());
  EXPECT_EQ(s.info().encoding, DepthEncoding::kMillimetres);
  EXPECT_EQ(s.info().intrinsics.width, kDummyW);
  EXPECT_EQ(s.info().intrinsics_source, "defaults");  // the Dummy recorded no field of view
  const auto t0 = Clock::now();
  const std::vector<FrameMeta> metas = play(s, r);
  const double took_s = std::chrono::duration<double>(Clock::now() - t0).count();
  ASSERT_EQ(static_cast<int>(metas.size()), r.frames) << "every frame of the file, then the end";
  for (std::size_t k = 0; k < metas.size(); ++k) {
    EXPECT_EQ(metas[k].index, static_cast<std::int64_t>(k));
    EXPECT_EQ(metas[k].source_index, static_cast<std::int64_t>(k));
    EXPECT_EQ(metas[k].timestamp, k * kDummyPeriodUs);
    EXPECT_NEAR(metas[k].time_s, static_cast<double>(k) * 0.033, 1e-9);
  }
  EXPECT_EQ(s.frames_dropped(), 0u);
  std::vector<std::uint16_t> raw(static_cast<std::size_t>(kDummyW * kDummyH));
  auto end = s.read(raw);
  ASSERT_TRUE(end.ok());
  EXPECT_FALSE(end->has_value()) << "the end stays the end";
  std::printf("[ info     ] %d frames as fast as read in %.3f s\n", r.frames, took_s);
}

// An .oni written record by record (test::write_oni: what the daemon's OpenNI2 head scan plays)
// plays through OniFile with every sample, time stamp and frame number as written, and its field
// of view gives back the focal lengths it was written from (OniFile reports the field of view as
// a float: 1e-6 relative), the principal point at the image centre.
TEST(OpenNi2Source, AnOniWrittenFrameByFramePlaysBackExactly) {
  Intrinsics K;
  K.fx = 580.5;
  K.fy = 577.25;
  constexpr int kFrames = 6;
  std::vector<std::vector<std::uint16_t>> frames(kFrames);
  std::vector<std::uint64_t> stamps(kFrames);
  for (int k = 0; k < kFrames; ++k) {
    auto& f = frames[static_cast<std::size_t>(k)];
    f.resize(static_cast<std::size_t>(K.width * K.height));
    for (std::size_t i = 0; i < f.size(); ++i) f[i] = static_cast<std::uint16_t>((i * 7 + static_cast<std::size_t>(k) * 131) % 9000);
    f[static_cast<std::size_t>(k)] = 0;  // no data
    stamps[static_cast<std::size_t>(k)] = 1000 + static_cast<std::uint64_t>(k) * 33333;
  }
  const fs::path file = temp_path("written");
  ASSERT_TRUE(test::write_oni(file, K, frames, stamps));
  auto src = make_openni2_source(oni_file(file));
  ASSERT_TRUE(src.ok()) << src.error().message;
  DepthSource& s = **src;
  EXPECT_EQ(s.info().encoding, DepthEncoding::kMillimetres);
  EXPECT_EQ(s.info().intrinsics_source, "device");
  const Intrinsics& got = s.info().intrinsics;
  EXPECT_EQ(got.width, K.width);
  EXPECT_EQ(got.height, K.height);
  EXPECT_NEAR(got.fx / K.fx, 1.0, 1e-6);
  EXPECT_NEAR(got.fy / K.fy, 1.0, 1e-6);
  EXPECT_EQ(got.cx, (K.width - 1) / 2.0);
  EXPECT_EQ(got.cy, (K.height - 1) / 2.0);
  std::vector<std::uint16_t> raw(static_cast<std::size_t>(K.width * K.height));
  for (int k = 0; k < kFrames; ++k) {
    auto m = s.read(raw);
    ASSERT_TRUE(m.ok()) << m.error().message;
    ASSERT_TRUE(m->has_value()) << "frame " << k;
    EXPECT_EQ((*m)->index, k);
    EXPECT_EQ((*m)->source_index, k);
    EXPECT_EQ((*m)->timestamp, stamps[static_cast<std::size_t>(k)]);
    EXPECT_NEAR((*m)->time_s, k * 0.033333, 1e-12);
    EXPECT_TRUE(raw == frames[static_cast<std::size_t>(k)]) << "frame " << k << " differs";
  }
  auto end = s.read(raw);
  ASSERT_TRUE(end.ok());
  EXPECT_FALSE(end->has_value());
  EXPECT_EQ(s.frames_dropped(), 0u);
  src->reset();
  fs::remove(file);
}

// Read to its end and closed, again and again: OniFile 2.2's player thread, left at the end of a
// file without repeat, spins through its unlocked list of streams and crashed when the stream
// was destroyed (this test, before the source turned repeat on: 8 of 12 runs crashed; closed
// half-way, 0 of 12). 40 files of 50 VGA frames.
TEST(OpenNi2Source, AnOniReadToItsEndClosesCleanlyEveryTime) {
  Intrinsics K;
  constexpr int kFrames = 50;
  std::vector<std::vector<std::uint16_t>> frames(kFrames, std::vector<std::uint16_t>(static_cast<std::size_t>(K.width * K.height), 800));
  std::vector<std::uint64_t> stamps(kFrames);
  for (int k = 0; k < kFrames; ++k) stamps[static_cast<std::size_t>(k)] = static_cast<std::uint64_t>(k) * 33333;
  const fs::path file = temp_path("to_its_end");
  ASSERT_TRUE(test::write_oni(file, K, frames, stamps));
  std::vector<std::uint16_t> raw(static_cast<std::size_t>(K.width * K.height));
  for (int round = 0; round < 40; ++round) {
    auto src = make_openni2_source(oni_file(file));
    ASSERT_TRUE(src.ok()) << src.error().message;
    ASSERT_EQ(read_to_end(**src, raw), kFrames) << "round " << round;
    src->reset();
  }
  fs::remove(file);
}

TEST(OpenNi2Source, AnOniRecordingPlaysPacedAtItsOwnSpeed) {
  const Recording& r = dummy_recording();
  auto src = make_openni2_source(oni_file(r.playable, true));
  ASSERT_TRUE(src.ok()) << src.error().message;
  const auto t0 = Clock::now();
  const std::vector<FrameMeta> metas = play(**src, r);
  const double took_s = std::chrono::duration<double>(Clock::now() - t0).count();
  // Every frame, except perhaps the last: the player repeats the file (see AnOniReadToItsEnd...)
  // and, at its end, hands over the first frame again at once, which may replace the last one
  // before it is read; then it is counted as dropped.
  const int played = static_cast<int>(metas.size());
  ASSERT_GE(played, r.frames - 1);
  ASSERT_LE(played, r.frames);
  for (int k = 0; k < played; ++k) EXPECT_EQ(metas[static_cast<std::size_t>(k)].source_index, k);
  // The player sleeps to each frame's time stamp: never faster than the recording.
  EXPECT_GE(took_s, 0.8 * (played - 1) * 0.033);
  EXPECT_EQ((*src)->frames_dropped(), static_cast<std::uint64_t>(r.frames - played));
}

TEST(OpenNi2Source, LiveAndRecordedSourcesCoexist) {
  const Recording& r = dummy_recording();
  auto live = make_openni2_source(device("Dummy"));
  ASSERT_TRUE(live.ok()) << live.error().message;
  auto oni = make_openni2_source(oni_file(r.playable));
  ASSERT_TRUE(oni.ok()) << oni.error().message;
  std::vector<std::uint16_t> raw(static_cast<std::size_t>(kDummyW * kDummyH));
  ASSERT_EQ(read_live(**live, 2, raw).size(), 2u);
  auto first = (*oni)->read(raw);
  ASSERT_TRUE(first.ok() && first->has_value());
  live->reset();  // one source going does not take OpenNI2 down under the other
  EXPECT_EQ(read_to_end(**oni, raw) + 1, r.frames);
}

}  // namespace
}  // namespace fm

