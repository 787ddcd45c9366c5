#include "drivers/depth/fakenect_recording.h"

#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include <gtest/gtest.h>

#include "storage/files/atomic_write.h"
#include "tests/support/temp_dir.h"

namespace fm {
namespace {

namespace fs = std::filesystem;

// One directory for the suite, removed at exit (it left 8 MB per run in /tmp before).
fs::path fresh_dir(const std::string& name) {
  static const test::TempDir root("fm-rec");
  const fs::path d = root.path() / name;
  fs::remove_all(d);
  return d;
}

std::vector<std::uint16_t> frame_pattern(int k) {
  std::vector<std::uint16_t> raw(640 * 480);
  for (std::size_t i = 0; i < raw.size(); ++i) raw[i] = static_cast<std::uint16_t>((i * 7 + static_cast<std::size_t>(k) * 131) % 2048);
  return raw;
}

fs::path write_recording(const std::string& name, int frames) {
  const fs::path dir = fresh_dir(name);
  auto w = FakenectWriter::create(dir, RecordingSidecar{});
  EXPECT_TRUE(w.ok());
  for (int k = 0; k < frames; ++k) EXPECT_TRUE(w->write_depth(frame_pattern(k), k / 30.0, static_cast<std::uint32_t>(k) * 100u).ok());
  EXPECT_TRUE(w->finish().ok());
  return dir;
}

std::string first_frame_file(const fs::path& dir) {
  std::ifstream index(dir / "INDEX.txt");
  std::string line;
  std::getline(index, line);
  return (dir / line).string();
}

TEST(FakenectRecording, RoundTripIsByteExactAndLittleEndian) {
  const fs::path dir = write_recording("roundtrip", 3);
  auto src = ReplaySource::open(dir);
  ASSERT_TRUE(src.ok()) << src.error().message;
  EXPECT_EQ((*src)->num_frames(), 3u);
  EXPECT_EQ((*src)->info().model, "kinect1");
  EXPECT_DOUBLE_EQ((*src)->info().intrinsics.fx, 575.816);
  std::vector<std::uint16_t> raw(640 * 480);
  for (int k = 0; k < 3; ++k) {
    auto meta = (*src)->read(raw);
    ASSERT_TRUE(meta.ok()) << meta.error().message;
    ASSERT_TRUE(meta->has_value());
    EXPECT_EQ((*meta)->index, k);
    EXPECT_EQ((*meta)->timestamp, static_cast<std::uint32_t>(k) * 100u);
    EXPECT_EQ(raw, frame_pattern(k));
  }
  auto end = (*src)->read(raw);
  ASSERT_TRUE(end.ok());
  EXPECT_FALSE(end->has_value());
  // The bytes on disk: header then low byte first, on every host.
  auto bytes = read_file_limited(first_frame_file(dir), 1u << 22);
  ASSERT_TRUE(bytes.ok());
  const std::string header = "P5 640 480 65535\n";
  ASSERT_EQ(bytes->substr(0, header.size()), header);
  const std::uint16_t v1 = frame_pattern(0)[1];
  EXPECT_EQ(static_cast<unsigned char>((*bytes)[header.size() + 2]), v1 & 0xff);
  EXPECT_EQ(static_cast<unsigned char>((*bytes)[header.size() + 3]), v1 >> 8);
}

TEST(FakenectRecording, RefusesToOverwriteARecording) {
  const fs::path dir = write_recording("overwrite", 1);
  EXPECT_FALSE(FakenectWriter::create(dir, RecordingSidecar{}).ok());
}

// Each corruption must give a one-line error naming the problem.
void expect_open_error(const fs::path& dir, const std::string& word) {
  auto src = ReplaySource::open(dir);
  ASSERT_FALSE(src.ok()) << "expected an error containing '" << word << "'";
  EXPECT_NE(src.error().message.find(word), std::string::npos) << src.error().message;
  EXPECT_EQ(src.error().message.find('\n'), std::string::npos);
}

TEST(FakenectRecording, MalformedRecordingsAreRefused) {
  {
    const fs::path dir = write_recording("badsidecar", 2);
    ASSERT_TRUE(write_file_atomic(dir / kSidecarName, "{\"sensor\": \"kinect1\", \"intrinsics\": [1,2]").ok());
    expect_open_error(dir, "JSON");
  }
  {
    const fs::path dir = write_recording("noindex", 2);
    fs::remove(dir / "INDEX.txt");
    expect_open_error(dir, "INDEX.txt");
  }
  {
    const fs::path dir = write_recording("wrongsize", 2);
    ASSERT_TRUE(write_file_atomic(dir / kSidecarName,
                                  R"({"sensor":"kinect1","intrinsics":{"fx":575.8,"fy":575.8,"cx":160,"cy":120,"width":320,"height":240}})")
                    .ok());
    expect_open_error(dir, "no usable depth frame (2 listed: 0 missing, 2 of the wrong size)");
  }
  {
    const fs::path dir = write_recording("oddsize", 1);
    ASSERT_TRUE(write_file_atomic(dir / kSidecarName,
                                  R"({"sensor":"kinect1","intrinsics":{"fx":575.8,"fy":575.8,"cx":160,"cy":120,"width":322,"height":240}})")
                    .ok());
    expect_open_error(dir, "multiple of 4");
  }
  {
    const fs::path dir = write_recording("traversal", 1);
    ASSERT_TRUE(write_file_atomic(dir / "INDEX.txt", "d-0.0-0-../../etc/passwd\n").ok());
    expect_open_error(dir, "outside");
  }
  {
    const fs::path dir = write_recording("garbageindex", 1);
    ASSERT_TRUE(write_file_atomic(dir / "INDEX.txt", "hello world\n").ok());
    expect_open_error(dir, "INDEX.txt line 1");
  }
  {
    const fs::path dir = write_recording("empty", 1);
    ASSERT_TRUE(write_file_atomic(dir / "INDEX.txt", "a-0.1-5-accel.dump\n").ok());  // no depth frame
    expect_open_error(dir, "no usable depth frame");
  }
  {
    const fs::path dir = write_recording("allmissing", 2);
    for (const auto& e : fs::directory_iterator(dir)) {
      if (e.path().extension() == ".pgm") fs::remove(e.path());
    }
    expect_open_error(dir, "2 listed: 2 missing");
  }
}

// What fakenect-record writes: no sidecar, accelerometer and RGB files interleaved, wall-clock
// time stamps; and what a real recording may hold: a listed file missing or cut short (the index
// line is written before the file), a frame repeated or out of order, frames the sensor dropped.
TEST(FakenectRecording, ReadsRecordingsAsTheWorldWritesThem) {
  const fs::path dir = fresh_dir("world");
  RecordingSidecar sc;
  sc.write = false;
  auto w = FakenectWriter::create(dir, sc);
  ASSERT_TRUE(w.ok());
  const double t0 = 1765900000.25;
  // The sensor tilted up by 10 deg: gravity has a -z component in the camera frame.
  const double tilt = 10.0 * 3.14159265358979323846 / 180.0;
  const Vec3 g(0.0, std::cos(tilt), -std::sin(tilt));
  std::vector<std::uint8_t> rgb(640 * 480 * 3, 7);
  const std::array<int, 9> frames{0, 1, 2, 3, 4, 5, 6, 9, 10};  // 7 and 8 dropped by the sensor
  for (const int k : frames) {
    ASSERT_TRUE(w->write_depth(frame_pattern(k), t0 + k / 30.0, static_cast<std::uint32_t>(k) * 2000000u).ok());
    ASSERT_TRUE(w->write_accel(kinect_accel_counts(g), t0 + k / 30.0 + 0.001, static_cast<std::uint32_t>(k) * 2000000u).ok());
    if (k % 3 == 0) {
      ASSERT_TRUE(w->write_rgb(rgb, t0 + k / 30.0 + 0.01, static_cast<std::uint32_t>(k) * 2000000u + 7u).ok());
    }
  }
  ASSERT_TRUE(w->finish().ok());
  EXPECT_FALSE(fs::exists(dir / kSidecarName));
  // A duplicate and an out-of-order line, a listed file that was never written, one cut short.
  auto index = read_file_limited(dir / "INDEX.txt", 1 << 20);
  ASSERT_TRUE(index.ok());
  std::string edited, depth_names[12];
  {
    std::istringstream in(*index);
    std::string l;
    int d = 0;
    while (std::getline(in, l)) {
      edited += l + "\n";
      if (l[0] != 'd') continue;
      depth_names[d] = l;
      if (d++ == 3) edited += l + "\n";  // listed twice in a row
    }
  }
  edited += depth_names[1] + "\nd-1765900009.000000-999.pgm\n";  // out of order; never written
  ASSERT_TRUE(write_file_atomic(dir / "INDEX.txt", edited).ok());
  fs::resize_file(dir / depth_names[5], 1000);
  auto src = ReplaySource::open(dir);
  ASSERT_TRUE(src.ok()) << src.error().message;
  const ReplayReport& r = (*src)->report();
  EXPECT_FALSE(r.has_sidecar);
  EXPECT_EQ(r.intrinsics_source, "defaults");
  EXPECT_EQ((*src)->info().intrinsics.fx, 575.816);
  EXPECT_EQ(r.depth_listed, 12);
  EXPECT_EQ(r.rgb_listed, 4);  // frames 0, 3, 6, 9
  EXPECT_EQ(r.accel_listed, 9);
  EXPECT_EQ(r.accel_samples, 9);
  EXPECT_EQ(r.skipped_truncated, 1);   // frame 5
  EXPECT_EQ(r.skipped_duplicate, 1);   // frame 3 again (same sensor time stamp)
  EXPECT_EQ(r.skipped_missing, 1);     // the file never written
  EXPECT_EQ(r.skipped_out_of_order, 1);  // frame 1 after frame 10
  EXPECT_EQ(r.gaps, 2);                // 4 -> 6 (5 was cut) and 6 -> 9
  EXPECT_EQ(r.frames_lost_in_gaps, 3);
  EXPECT_EQ((*src)->num_frames(), 8u);
  ASSERT_TRUE((*src)->info().gravity_cam.has_value());
  EXPECT_LT(((*src)->info().gravity_cam.value() - g).norm(), 2.0 / 819.0);  // the counts' rounding
  // Times relative to the first frame; every kept frame's bytes as written.
  std::vector<std::uint16_t> raw(640 * 480);
  const std::array<int, 8> kept{0, 1, 2, 3, 4, 6, 9, 10};
  for (std::size_t i = 0; i < kept.size(); ++i) {
    auto m = (*src)->read(raw);
    ASSERT_TRUE(m.ok() && m->has_value());
    EXPECT_NEAR((*m)->time_s, kept[i] / 30.0, 1e-5);
    EXPECT_EQ((*m)->index, static_cast<std::int64_t>(i));
    EXPECT_EQ(raw, frame_pattern(kept[i]));
  }
  EXPECT_FALSE((*src)->read(raw)->has_value());
}

TEST(FakenectRecording, AccelerometerCountsFollowTheKinectConvention) {
  const auto level = kinect_accel_counts(Vec3(0.0, 1.0, 0.0));  // y down in the camera: a level sensor
  EXPECT_EQ(level[0], 0);
  EXPECT_EQ(level[1], 819);
  EXPECT_EQ(level[2], 0);
  const auto up = kinect_accel_counts(Vec3(0.0, std::cos(0.2), -std::sin(0.2)));  // looking up
  EXPECT_GT(up[2], 0);  // the reaction to gravity has a forward component
}

TEST(FakenectRecording, IntrinsicsFiles) {
  const fs::path dir = fresh_dir("intr");
  fs::create_directories(dir);
  ASSERT_TRUE(write_file_atomic(dir / "k.json", R"({"fx":580,"fy":581,"cx":319.5,"cy":239.5,"width":640,"height":480})").ok());
  auto K = read_intrinsics_file(dir / "k.json");
  ASSERT_TRUE(K.ok()) << K.error().message;
  EXPECT_EQ(K->fy, 581);
  ASSERT_TRUE(write_file_atomic(dir / "s.json", R"({"sensor":"kinect1","intrinsics":{"fx":580,"fy":581,"cx":319.5,"cy":239.5,"width":640,"height":480}})").ok());
  EXPECT_TRUE(read_intrinsics_file(dir / "s.json").ok());  // a sidecar holds them too
  for (const char* bad : {R"({"fx":580})", R"({"fx":-1,"fy":581,"cx":0,"cy":0,"width":640,"height":480})",
                          R"({"fx":580,"fy":581,"cx":0,"cy":0,"width":641,"height":480})", "[1,2]", "nonsense"}) {
    ASSERT_TRUE(write_file_atomic(dir / "b.json", bad).ok());
    EXPECT_FALSE(read_intrinsics_file(dir / "b.json").ok()) << bad;
  }
  EXPECT_FALSE(read_intrinsics_file(dir / "none.json").ok());
  const fs::path rec = write_recording("given", 1);
  fs::remove(rec / kSidecarName);
  ReplayOptions o;
  o.intrinsics = *K;
  auto src = ReplaySource::open(rec, o);
  ASSERT_TRUE(src.ok());
  EXPECT_EQ((*src)->info().intrinsics.fy, 581);
  EXPECT_EQ((*src)->report().intrinsics_source, "given");
}

// A frame damaged after open() (or with values beyond 11 bits) is skipped and counted; the
// replay goes on with the next one.
TEST(FakenectRecording, ADamagedFrameIsSkippedOnRead) {
  const fs::path dir = write_recording("corrupt", 3);
  const std::string file = first_frame_file(dir);
  auto src = ReplaySource::open(dir);
  ASSERT_TRUE(src.ok());
  {
    auto bytes = read_file_limited(file, 1u << 22);
    std::string b = *bytes;
    b[0] = 'X';  // header
    ASSERT_TRUE(write_file_atomic(file, b).ok());
  }
  std::vector<std::uint16_t> raw(640 * 480);
  auto r = (*src)->read(raw);
  ASSERT_TRUE(r.ok() && r->has_value());
  EXPECT_EQ(raw, frame_pattern(1));
  EXPECT_EQ((*src)->report().skipped_unreadable, 1);

  auto bytes = read_file_limited(file, 1u << 22);
  std::string b = *bytes;
  b[0] = 'P';
  b[b.size() - 1] = static_cast<char>(0xff);  // last pixel 0xff.. > 2047
  ASSERT_TRUE(write_file_atomic(file, b).ok());
  auto src2 = ReplaySource::open(dir);
  ASSERT_TRUE(src2.ok());
  auto r2 = (*src2)->read(raw);
  ASSERT_TRUE(r2.ok() && r2->has_value());
  EXPECT_EQ(raw, frame_pattern(1));
  EXPECT_EQ((*src2)->report().skipped_unreadable, 1);
}

// Millimetre recordings ("depth_format": "mm"): the same P5 files with all 16 bits used, read
// back as kMillimetres without the 11-bit check; the writer refuses what cannot be read back.
TEST(FakenectRecording, MillimetreRecordingsRoundTrip) {
  const fs::path dir = fresh_dir("mm");
  RecordingSidecar sc;
  sc.encoding = DepthEncoding::kMillimetres;
  auto w = FakenectWriter::create(dir, sc);
  ASSERT_TRUE(w.ok()) << w.error().message;
  std::vector<std::uint16_t> mm(640 * 480);
  for (std::size_t i = 0; i < mm.size(); ++i) mm[i] = static_cast<std::uint16_t>(i % 7 == 0 ? 0 : 400 + (i * 13) % 60000);
  ASSERT_TRUE(w->write_depth(mm, 0.0, 0).ok());
  ASSERT_TRUE(w->write_depth(mm, 1 / 30.0, 100).ok());
  ASSERT_TRUE(w->finish().ok());
  auto sidecar = read_file_limited(dir / kSidecarName, 1u << 20);
  ASSERT_TRUE(sidecar.ok());
  EXPECT_NE(sidecar->find("\"depth_format\": \"mm\""), std::string::npos) << *sidecar;
  auto src = ReplaySource::open(dir);
  ASSERT_TRUE(src.ok()) << src.error().message;
  EXPECT_EQ((*src)->info().encoding, DepthEncoding::kMillimetres);
  std::vector<std::uint16_t> raw(640 * 480);
  for (int k = 0; k < 2; ++k) {
    auto m = (*src)->read(raw);
    ASSERT_TRUE(m.ok() && m->has_value());
    EXPECT_EQ(raw, mm);
  }
  EXPECT_EQ((*src)->report().skipped_unreadable, 0);
  // A disparity recording keeps its encoding (and the 11-bit check).
  auto disparity = ReplaySource::open(write_recording("raw11", 1));
  ASSERT_TRUE(disparity.ok());
  EXPECT_EQ((*disparity)->info().encoding, DepthEncoding::kKinectDisparity11);
}

TEST(FakenectRecording, MillimetreRecordingsNeedTheirSidecar) {
  RecordingSidecar sc;
  sc.encoding = DepthEncoding::kMillimetres;
  sc.write = false;  // fakenect-record's format: a reader would take millimetres for disparity
  auto w = FakenectWriter::create(fresh_dir("mm_nosidecar"), sc);
  ASSERT_FALSE(w.ok());
  EXPECT_EQ(w.error().code, ErrorCode::kInvalidArgument);
  // Nor does a disparity recording take values beyond 11 bits.
  auto d = FakenectWriter::create(fresh_dir("raw11_big"), RecordingSidecar{});
  ASSERT_TRUE(d.ok());
  std::vector<std::uint16_t> big(640 * 480, 2048);
  EXPECT_FALSE(d->write_depth(big, 0.0, 0).ok());
  // An unknown depth_format is refused by name.
  const fs::path dir = write_recording("badformat", 1);
  ASSERT_TRUE(write_file_atomic(dir / kSidecarName,
                                R"({"sensor":"kinect1","depth_format":"um","intrinsics":{"fx":575.8,"fy":575.8,"cx":320,"cy":240,"width":640,"height":480}})")
                  .ok());
  expect_open_error(dir, "depth_format um");
}

}  // namespace
}  // namespace fm
