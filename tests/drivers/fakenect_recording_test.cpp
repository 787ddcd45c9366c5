#include "drivers/depth/fakenect_recording.h"

#include <filesystem>
#include <fstream>
#include <random>

#include <gtest/gtest.h>

#include "storage/files/atomic_write.h"

namespace fm {
namespace {

namespace fs = std::filesystem;

fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::path(::testing::TempDir()) / ("fm_rec_" + name + "_" + std::to_string(::getpid()));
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
    const fs::path dir = write_recording("nosidecar", 2);
    fs::remove(dir / kSidecarName);
    expect_open_error(dir, "sidecar");
  }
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
    const fs::path dir = write_recording("missingframe", 2);
    fs::remove(first_frame_file(dir));
    expect_open_error(dir, "missing");
  }
  {
    const fs::path dir = write_recording("truncated", 2);
    fs::resize_file(first_frame_file(dir), 1000);
    expect_open_error(dir, "bytes");
  }
  {
    const fs::path dir = write_recording("wrongsize", 2);
    ASSERT_TRUE(write_file_atomic(dir / kSidecarName,
                                  R"({"sensor":"kinect1","intrinsics":{"fx":575.8,"fy":575.8,"cx":160,"cy":120,"width":320,"height":240}})")
                    .ok());
    expect_open_error(dir, "expected");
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
    expect_open_error(dir, "no depth frame");
  }
}

TEST(FakenectRecording, CorruptFrameContentIsAnErrorOnRead) {
  const fs::path dir = write_recording("corrupt", 2);
  const std::string file = first_frame_file(dir);
  {
    auto bytes = read_file_limited(file, 1u << 22);
    std::string b = *bytes;
    b[0] = 'X';  // header
    ASSERT_TRUE(write_file_atomic(file, b).ok());
  }
  auto src = ReplaySource::open(dir);
  ASSERT_TRUE(src.ok());
  std::vector<std::uint16_t> raw(640 * 480);
  auto r = (*src)->read(raw);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("header"), std::string::npos);

  auto bytes = read_file_limited(file, 1u << 22);
  std::string b = *bytes;
  b[0] = 'P';
  b[b.size() - 1] = static_cast<char>(0xff);  // last pixel 0xff.. > 2047
  ASSERT_TRUE(write_file_atomic(file, b).ok());
  auto src2 = ReplaySource::open(dir);
  ASSERT_TRUE(src2.ok());
  auto r2 = (*src2)->read(raw);
  ASSERT_FALSE(r2.ok());
  EXPECT_NE(r2.error().message.find("11-bit"), std::string::npos);
}

}  // namespace
}  // namespace fm
