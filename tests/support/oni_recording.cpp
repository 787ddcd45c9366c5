#include "tests/support/oni_recording.h"

#include <OpenNI.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <mutex>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "drivers/depth/fakenect_recording.h"
#include "drivers/depth/openni2_source.h"

namespace fm::test {
namespace oni_recording {  // this file's own names (test executables are unity builds)
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// Every Dummy frame the C++ API's listener sees, as the stream gave it.
class Capture : public openni::VideoStream::NewFrameListener {
 public:
  void onNewFrame(openni::VideoStream& stream) override {
    openni::VideoFrameRef f;
    if (stream.readFrame(&f) != openni::STATUS_OK || !f.isValid()) return;
    const auto* p = static_cast<const std::uint16_t*>(f.getData());
    std::lock_guard lock(mu_);
    frames_.push_back({f.getTimestamp(), std::vector<std::uint16_t>(p, p + kDummyW * kDummyH)});
  }
  std::size_t size() {
    std::lock_guard lock(mu_);
    return frames_.size();
  }
  std::vector<Original> frames() {
    std::lock_guard lock(mu_);
    return frames_;
  }

 private:
  std::mutex mu_;
  std::vector<Original> frames_;
};

void wait_for(Capture& cap, std::size_t n) {
  const auto end = Clock::now() + std::chrono::seconds(10);
  while (cap.size() < n && Clock::now() < end) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_GE(cap.size(), n) << "the Dummy stream stalled";
}

// The .oni record layout (OpenNI2's file format, native little-endian, packed): a 24-byte file
// header, then records of {u32 magic "NIR\0", u32 type, u32 node, u32 fields size (header
// included), u32 payload size, u64 undo position} + fields + payload, up to an END record.
// A property record's fields: {u32 n, name with its NUL (n bytes), u32 size, data}.
constexpr std::uint32_t kRecordMagic = 0x0052494E;
constexpr std::uint32_t kIntProperty = 0x03, kGeneralProperty = 0x06, kNodeRemoved = 0x07, kNodeDataBegin = 0x08,
                        kNodeStateReady = 0x09, kNewData = 0x0A, kEnd = 0x0B, kNodeAdded = 0x0D, kSeekTable = 0x0E;
constexpr std::size_t kFileHeader = 24, kRecordHeader = 28;

std::uint32_t u32_at(const std::string& b, std::size_t at) {
  std::uint32_t v = 0;
  for (int k = 3; k >= 0; --k) v = (v << 8) | static_cast<unsigned char>(b[at + static_cast<std::size_t>(k)]);
  return v;
}
void put_u32(std::string& b, std::uint32_t v) {
  for (int k = 0; k < 4; ++k) b.push_back(static_cast<char>((v >> (8 * k)) & 0xff));
}
void put_u64(std::string& b, std::uint64_t v) {
  for (int k = 0; k < 8; ++k) b.push_back(static_cast<char>((v >> (8 * k)) & 0xff));
}
void put_f64(std::string& b, double v) {
  std::uint64_t u = 0;
  std::memcpy(&u, &v, sizeof u);
  put_u64(b, u);
}
// A string field: its length with the NUL, then the characters and the NUL.
void put_name(std::string& b, const std::string& name) {
  put_u32(b, static_cast<std::uint32_t>(name.size() + 1));
  b.append(name);
  b.push_back('\0');
}

// One record: the header (fields size counts the header), `fields`, then `payload_size` bytes
// of payload that the caller appends.
void put_record(std::string& b, std::uint32_t type, std::uint32_t node, const std::string& fields, std::uint32_t payload_size,
                std::uint64_t undo) {
  put_u32(b, kRecordMagic);
  put_u32(b, type);
  put_u32(b, node);
  put_u32(b, static_cast<std::uint32_t>(kRecordHeader + fields.size()));
  put_u32(b, payload_size);
  put_u64(b, undo);
  b.append(fields);
}
void put_property(std::string& b, std::uint32_t type, const std::string& name, const std::string& data) {
  std::string f;
  put_name(f, name);
  put_u32(f, static_cast<std::uint32_t>(data.size()));
  f.append(data);
  put_record(b, type, 1, f, 0, 0);
}
void put_int_property(std::string& b, const std::string& name, std::uint64_t v) {
  std::string d;
  put_u64(d, v);
  put_property(b, kIntProperty, name, d);
}

// The threads of this process now (/proc/self/task).
std::size_t thread_count() {
  std::error_code ec;
  std::size_t n = 0;
  for (auto it = fs::directory_iterator("/proc/self/task", ec); !ec && it != fs::directory_iterator(); it.increment(ec)) ++n;
  return n;
}

// The DummyDevice's stream thread (OpenNI2 2.2) is started by start() and never joined: stop()
// only clears its running flag, and the thread leaves its loop when it next wakes (it sleeps
// a frame period between frames). Destroyed, or its driver unloaded at OpenNI2's shutdown,
// while it still sleeps, it wakes in freed code: a crash, seen here under load with a fixed
// 80 ms wait. So wait until the thread is gone: the process has no more threads than before
// start() (bounded: 5 s, then go on as before).
void wait_for_dummy_thread_exit(std::size_t threads_before_start) {
  const auto end = Clock::now() + std::chrono::seconds(5);
  while (thread_count() > threads_before_start && Clock::now() < end) std::this_thread::sleep_for(std::chrono::milliseconds(5));
}

}  // namespace
}  // namespace oni_recording

using namespace oni_recording;

std::vector<Original> record_dummy(const fs::path& path, std::size_t frames) {
  auto lease = OpenNi2Lease::acquire();  // the C++ API below needs OpenNI2 initialised
  EXPECT_TRUE(lease.ok());
  openni::Device dev;
  EXPECT_EQ(dev.open("Dummy"), openni::STATUS_OK) << openni::OpenNI::getExtendedError();
  openni::VideoStream depth;
  EXPECT_EQ(depth.create(dev, openni::SENSOR_DEPTH), openni::STATUS_OK);
  Capture cap;
  depth.addNewFrameListener(&cap);
  const std::size_t threads_before_start = thread_count();
  EXPECT_EQ(depth.start(), openni::STATUS_OK);
  wait_for(cap, 1);
  openni::Recorder rec;
  EXPECT_EQ(rec.create(path.c_str()), openni::STATUS_OK);
  EXPECT_EQ(rec.attach(depth, false), openni::STATUS_OK);
  EXPECT_EQ(rec.start(), openni::STATUS_OK);
  wait_for(cap, cap.size() + frames);
  rec.stop();
  rec.destroy();  // writes the seek table and the frame count, closes the file
  wait_for(cap, cap.size() + 2);
  depth.removeNewFrameListener(&cap);
  depth.stop();
  wait_for_dummy_thread_exit(threads_before_start);
  depth.destroy();
  dev.close();
  return cap.frames();
}

OniPatch inspect_oni(const fs::path& path, bool add_cropping) {
  std::ifstream in(path, std::ios::binary);
  std::string b((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  OniPatch out;
  std::size_t at = kFileHeader;
  while (at + kRecordHeader <= b.size()) {
    EXPECT_EQ(u32_at(b, at), kRecordMagic) << "at " << at;
    if (u32_at(b, at) != kRecordMagic) break;
    const std::uint32_t type = u32_at(b, at + 4), node = u32_at(b, at + 8);
    const std::size_t size = std::size_t{u32_at(b, at + 12)} + u32_at(b, at + 16);
    if (type == kEnd) break;
    if (type == kNewData) ++out.data_records;
    if (add_cropping && type == kIntProperty && b.compare(at + 32, 15, std::string("xnIsGenerating\0", 15)) == 0) {
      std::string rec;
      put_u32(rec, kRecordMagic);
      put_u32(rec, kGeneralProperty);
      put_u32(rec, node);
      put_u32(rec, 0);  // fields size, below
      put_u32(rec, 0);  // no payload
      rec.append(8, '\0');  // no undo record
      put_u32(rec, 11);
      rec.append("xnCropping", 11);  // with its NUL
      put_u32(rec, 12);              // XnCropping: u32 enabled, u16 x, y, width, height
      rec.append(12, '\0');
      std::string fields;
      put_u32(fields, static_cast<std::uint32_t>(rec.size()));
      rec.replace(12, 4, fields);
      EXPECT_EQ(rec.size(), size);
      if (rec.size() == size) {
        b.replace(at, size, rec);
        out.patched = true;
      }
    }
    at += size;
  }
  if (out.patched) std::ofstream(path, std::ios::binary | std::ios::trunc) << b;
  return out;
}

bool write_oni(const fs::path& path, const Intrinsics& K, std::span<const std::vector<std::uint16_t>> frames,
               std::span<const std::uint64_t> timestamps_us) {
  const auto w = static_cast<std::uint32_t>(K.width), h = static_cast<std::uint32_t>(K.height);
  const std::uint32_t frame_bytes = w * h * 2;
  EXPECT_EQ(frames.size(), timestamps_us.size());
  EXPECT_FALSE(frames.empty());
  if (frames.empty() || frames.size() != timestamps_us.size()) return false;
  for (const auto& f : frames) {
    EXPECT_EQ(f.size(), std::size_t{w} * h);
    if (f.size() != std::size_t{w} * h) return false;
  }
  const auto n = static_cast<std::uint32_t>(frames.size());
  // The file header: "NI10", version 1.0.1.0, the greatest time stamp (the Recorder leaves it
  // at -1), the greatest node id.
  std::string b("NI10", 4);
  b.append("\x01\x00\x01\x00\x00\x00\x00\x00", 8);
  put_u64(b, ~std::uint64_t{0});
  put_u32(b, 1);
  // The node, its codec, frame count, time span and the seek table's place (filled in below).
  const std::size_t node_at = b.size();
  std::string node;
  put_name(node, "Depth");
  put_u32(node, 2);           // XN_NODE_TYPE_DEPTH
  node.append("NONE", 4);     // XN_CODEC_UNCOMPRESSED
  put_u32(node, n);
  put_u64(node, timestamps_us.front());
  put_u64(node, timestamps_us.back());
  const std::size_t seek_field = b.size() + kRecordHeader + node.size();
  put_u64(node, 0);
  put_record(b, kNodeAdded, 1, node, 0, 0);
  // Its properties, as the Recorder writes a depth stream's.
  put_int_property(b, "oniRequiredFrameSize", frame_bytes);
  put_property(b, kGeneralProperty, "xnCropping", std::string(12, '\0'));  // off: u32 enabled, u16 x, y, width, height
  put_int_property(b, "xnDeviceMaxDepth", 10000);
  put_int_property(b, "xnSupportedMapOutputModesCount", 1);
  std::string mode;  // XnMapOutputMode: u32 x resolution, y resolution, fps
  put_u32(mode, w);
  put_u32(mode, h);
  put_u32(mode, 30);
  put_property(b, kGeneralProperty, "xnSupportedMapOutputModes", mode);
  put_property(b, kGeneralProperty, "xnMapOutputMode", mode);
  std::string formats;
  put_u32(formats, 8);
  put_property(b, kGeneralProperty, "xnSupportedPixelFormats", formats);
  put_int_property(b, "xnPixelFormat", 4);
  put_int_property(b, "oniPixelFormat", 100);  // ONI_PIXEL_FORMAT_DEPTH_1_MM
  std::string fov;  // XnFieldOfView: double horizontal, vertical (radians)
  put_f64(fov, 2.0 * std::atan(K.width / (2.0 * K.fx)));
  put_f64(fov, 2.0 * std::atan(K.height / (2.0 * K.fy)));
  put_property(b, kGeneralProperty, "xnFOV", fov);
  put_record(b, kNodeStateReady, 1, "", 0, 0);
  std::string begin;  // frame count and greatest time stamp: the Recorder leaves them at -1
  put_u32(begin, ~std::uint32_t{0});
  put_u64(begin, ~std::uint64_t{0});
  put_record(b, kNodeDataBegin, 1, begin, 0, 0);
  // The frames; each record's undo position is the previous frame's record.
  std::vector<std::uint64_t> at(n);
  std::uint64_t previous = 0;
  for (std::uint32_t k = 0; k < n; ++k) {
    at[k] = b.size();
    std::string f;
    put_u64(f, timestamps_us[k]);
    put_u32(f, k + 1);
    put_record(b, kNewData, 1, f, frame_bytes, previous);
    for (std::uint16_t v : frames[k]) {
      b.push_back(static_cast<char>(v & 0xff));
      b.push_back(static_cast<char>(v >> 8));
    }
    previous = at[k];
  }
  put_record(b, kNodeRemoved, 1, "", 0, node_at);
  // The seek table: an empty first entry, then {time stamp, configuration 0, position} per frame.
  const std::uint64_t seek_at = b.size();
  std::string table;
  table.append(20, '\0');
  for (std::uint32_t k = 0; k < n; ++k) {
    put_u64(table, timestamps_us[k]);
    put_u32(table, 0);
    put_u64(table, at[k]);
  }
  put_record(b, kSeekTable, 1, "", static_cast<std::uint32_t>(table.size()), 0);
  b.append(table);
  put_record(b, kEnd, 0, "", 0, 0);
  std::string pos;
  put_u64(pos, seek_at);
  b.replace(seek_field, 8, pos);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << b;
  out.close();
  EXPECT_TRUE(out.good()) << path;
  return out.good();
}

int oni_from_recording(const fs::path& recording, const fs::path& oni) {
  auto src = ReplaySource::open(recording);
  EXPECT_TRUE(src.ok()) << (src ? "" : src.error().message);
  if (!src) return 0;
  const SensorInfo& info = (*src)->info();
  EXPECT_EQ(info.encoding, DepthEncoding::kMillimetres) << recording;
  if (info.encoding != DepthEncoding::kMillimetres) return 0;
  const Intrinsics& K = info.intrinsics;
  std::vector<std::vector<std::uint16_t>> frames;
  std::vector<std::uint64_t> stamps;
  std::vector<std::uint16_t> raw(static_cast<std::size_t>(K.width) * static_cast<std::size_t>(K.height));
  for (;;) {
    auto f = (*src)->read(raw);
    EXPECT_TRUE(f.ok()) << (f ? "" : f.error().message);
    if (!f || !f->has_value()) break;
    frames.push_back(raw);
    stamps.push_back(static_cast<std::uint64_t>(std::llround((*f)->time_s * 1e6)));
  }
  return write_oni(oni, K, frames, stamps) ? static_cast<int>(frames.size()) : 0;
}

}  // namespace fm::test
