#include "tests/support/oni_recording.h"

#include <OpenNI.h>

#include <chrono>
#include <fstream>
#include <iterator>
#include <mutex>
#include <string>
#include <thread>

#include <gtest/gtest.h>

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
constexpr std::uint32_t kIntProperty = 0x03, kGeneralProperty = 0x06, kNewData = 0x0A, kEnd = 0x0B;
constexpr std::size_t kFileHeader = 24, kRecordHeader = 28;

std::uint32_t u32_at(const std::string& b, std::size_t at) {
  std::uint32_t v = 0;
  for (int k = 3; k >= 0; --k) v = (v << 8) | static_cast<unsigned char>(b[at + static_cast<std::size_t>(k)]);
  return v;
}
void put_u32(std::string& b, std::uint32_t v) {
  for (int k = 0; k < 4; ++k) b.push_back(static_cast<char>((v >> (8 * k)) & 0xff));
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


}  // namespace fm::test
