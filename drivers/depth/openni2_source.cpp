#include "drivers/depth/openni2_source.h"

#include <OniCAPI.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <mutex>
#include <thread>

#include "drivers/depth/live_frame_ring.h"

namespace fm {

Intrinsics openni2_intrinsics_from_fov(int w, int h, double hfov_rad, double vfov_rad) {
  Intrinsics K;
  K.width = w;
  K.height = h;
  K.fx = w / (2.0 * std::tan(hfov_rad / 2.0));
  K.fy = h / (2.0 * std::tan(vfov_rad / 2.0));
  K.cx = (w - 1) / 2.0;  // see the header: pixel centres at integer coordinates
  K.cy = (h - 1) / 2.0;
  return K;
}

Intrinsics openni2_default_intrinsics(int w, int h) {
  constexpr double kDeg = 3.14159265358979323846 / 180.0;
  return openni2_intrinsics_from_fov(w, h, kOpenNi2DefaultHfovDeg * kDeg, kOpenNi2DefaultVfovDeg * kDeg);
}

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// OpenNI2's own initialisation counter is not thread-safe: ours, under a mutex, decides.
struct LeaseCount {
  std::mutex mu;
  int count = 0;
  bool initialised = false;  // never reset: see OpenNi2Lease::release()
};
LeaseCount& lease_count() {
  static LeaseCount c;  // trivially destructible in effect; constructed on first use
  return c;
}

// OpenNI2's extended error text, made one line (it is tab-indented, newline-separated).
std::string oni_error() {
  const char* e = oniGetExtendedError();
  std::string out;
  bool space = false;
  for (const char* p = e != nullptr ? e : ""; *p != '\0'; ++p) {
    const bool ws = *p == '\n' || *p == '\t' || *p == '\r' || *p == ' ';
    if (ws) {
      space = !out.empty();
      continue;
    }
    if (space) out += ' ';
    space = false;
    out += *p;
  }
  return out.empty() ? "no detail given" : out;
}

Error oni_fail(ErrorCode code, const std::string& what) { return make_error(code, "OpenNI2: " + what); }

struct DeviceCloser {
  void operator()(_OniDevice* d) const noexcept { oniDeviceClose(d); }
};
struct StreamDestroyer {
  void operator()(_OniStream* s) const noexcept { oniStreamDestroy(s); }
};
using DeviceHandle = std::unique_ptr<_OniDevice, DeviceCloser>;
using StreamHandle = std::unique_ptr<_OniStream, StreamDestroyer>;

template <typename T>
bool get_stream_property(OniStreamHandle s, int id, T& out) {
  int size = static_cast<int>(sizeof(T));
  return oniStreamGetProperty(s, id, &out, &size) == ONI_STATUS_OK && size == static_cast<int>(sizeof(T));
}

// A driver's string (names, firmware) as status can print it: printable ASCII (anything else
// becomes '?': the JSON of status must stay valid UTF-8), trailing blanks cut.
std::string trimmed(const char* s) {
  std::string out(s);
  for (char& c : out) {
    if (c < 0x20 || c > 0x7e) c = '?';
  }
  while (!out.empty() && out.back() == ' ') out.pop_back();
  return out;
}

// How one OpenNI2 frame becomes our frame: row stride, mirroring, 100 um -> mm. Allocates nothing.
struct FrameFormat {
  int width = 0, height = 0;
  bool millimetres = true;
  bool unmirror = false;

  bool matches(const OniFrame& f) const noexcept {
    const OniPixelFormat want = millimetres ? ONI_PIXEL_FORMAT_DEPTH_1_MM : ONI_PIXEL_FORMAT_DEPTH_100_UM;
    return f.width == width && f.height == height && f.videoMode.pixelFormat == want && f.data != nullptr &&
           f.stride >= 2 * width && static_cast<long long>(f.stride) * height <= f.dataSize;
  }
  void copy(const OniFrame& f, std::span<std::uint16_t> out) const noexcept {
    const auto* bytes = static_cast<const unsigned char*>(f.data);
    const auto w = static_cast<std::size_t>(width);
    for (int y = 0; y < height; ++y) {
      const auto* row = reinterpret_cast<const std::uint16_t*>(bytes + static_cast<std::size_t>(y) * static_cast<std::size_t>(f.stride));
      std::uint16_t* dst = out.data() + static_cast<std::size_t>(y) * w;
      if (millimetres && !unmirror) {
        std::memcpy(dst, row, 2 * w);
        continue;
      }
      for (std::size_t x = 0; x < w; ++x) {
        std::uint16_t v = row[unmirror ? w - 1 - x : x];
        if (!millimetres) v = static_cast<std::uint16_t>((v + 5u) / 10u);  // 100 um -> mm, rounded
        dst[x] = v;
      }
    }
  }
};

// The stream's intrinsics and their source ("device" or "defaults").
void fill_intrinsics(OniStreamHandle s, int w, int h, SensorInfo& info) {
  float hfov = 0, vfov = 0;
  const bool have = get_stream_property(s, ONI_STREAM_PROPERTY_HORIZONTAL_FOV, hfov) &&
                    get_stream_property(s, ONI_STREAM_PROPERTY_VERTICAL_FOV, vfov) && hfov > 0.1f && hfov < 3.0f &&
                    vfov > 0.1f && vfov < 3.0f;
  info.intrinsics = have ? openni2_intrinsics_from_fov(w, h, hfov, vfov) : openni2_default_intrinsics(w, h);
  info.intrinsics_source = have ? "device" : "defaults";
}

// The threads of this process now (/proc/self/task; 0 if unreadable).
std::size_t process_thread_count() {
  std::error_code ec;
  std::size_t n = 0;
  for (auto it = fs::directory_iterator("/proc/self/task", ec); !ec && it != fs::directory_iterator(); it.increment(ec)) ++n;
  return n;
}

// Mirroring off; true if the frames must still be un-mirrored by us.
bool switch_off_mirroring(OniStreamHandle s, bool can_set) {
  const OniBool off = FALSE;
  if (can_set && oniStreamSetProperty(s, ONI_STREAM_PROPERTY_MIRRORING, &off, sizeof off) == ONI_STATUS_OK) return false;
  OniBool mirrored = FALSE;
  return get_stream_property(s, ONI_STREAM_PROPERTY_MIRRORING, mirrored) && mirrored != FALSE;  // unknown: not mirrored
}

struct OpenedStream {
  StreamHandle stream;
  FrameFormat format;
};

// The depth stream of an open device in its chosen mode. set_mode: a live device (a recording's
// mode is what it is).
Result<OpenedStream> open_depth_stream(OniDeviceHandle dev, const std::string& what, bool live) {
  const OniSensorInfo* si = oniDeviceGetSensorInfo(dev, ONI_SENSOR_DEPTH);
  if (si == nullptr) return oni_fail(ErrorCode::kUnsupported, what + " has no depth stream");
  OniStreamHandle raw = nullptr;
  if (oniDeviceCreateStream(dev, ONI_SENSOR_DEPTH, &raw) != ONI_STATUS_OK || raw == nullptr) {
    return oni_fail(ErrorCode::kIo, what + ": cannot create the depth stream: " + oni_error());
  }
  OpenedStream out;
  out.stream.reset(raw);
  OniVideoMode current{};
  if (!get_stream_property(raw, ONI_STREAM_PROPERTY_VIDEO_MODE, current)) {
    return oni_fail(ErrorCode::kIo, what + ": the depth stream has no video mode: " + oni_error());
  }
  OniVideoMode use = current;
  if (live) {
    std::vector<OpenNi2DepthMode> modes;
    std::vector<OniVideoMode> oni_modes;
    for (int i = 0; i < si->numSupportedVideoModes; ++i) {
      const OniVideoMode& m = si->pSupportedVideoModes[i];
      if (m.pixelFormat != ONI_PIXEL_FORMAT_DEPTH_1_MM && m.pixelFormat != ONI_PIXEL_FORMAT_DEPTH_100_UM) continue;
      modes.push_back({m.resolutionX, m.resolutionY, m.fps, m.pixelFormat == ONI_PIXEL_FORMAT_DEPTH_1_MM});
      oni_modes.push_back(m);
    }
    const auto k = choose_openni2_depth_mode(modes);
    if (!k) return oni_fail(ErrorCode::kUnsupported, what + " offers no millimetre depth mode with a size divisible by 4");
    use = oni_modes[*k];
    const bool same = use.pixelFormat == current.pixelFormat && use.resolutionX == current.resolutionX &&
                      use.resolutionY == current.resolutionY && use.fps == current.fps;
    // Only when it differs: the DummyDevice refuses any setVideoMode, even of its only mode.
    if (!same && oniStreamSetProperty(raw, ONI_STREAM_PROPERTY_VIDEO_MODE, &use, sizeof use) != ONI_STATUS_OK) {
      return oni_fail(ErrorCode::kIo, what + ": cannot set depth mode " + std::to_string(use.resolutionX) + "x" +
                                          std::to_string(use.resolutionY) + "@" + std::to_string(use.fps) + ": " + oni_error());
    }
  }
  if (use.pixelFormat != ONI_PIXEL_FORMAT_DEPTH_1_MM && use.pixelFormat != ONI_PIXEL_FORMAT_DEPTH_100_UM) {
    return oni_fail(ErrorCode::kUnsupported, what + ": depth pixel format " + std::to_string(use.pixelFormat) +
                                                 " is not millimetres or 100 um");
  }
  if (use.resolutionX <= 0 || use.resolutionY <= 0 || use.resolutionX % 4 != 0 || use.resolutionY % 4 != 0) {
    return oni_fail(ErrorCode::kUnsupported, what + ": depth size " + std::to_string(use.resolutionX) + "x" +
                                                 std::to_string(use.resolutionY) + " is not divisible by 4 (the depth pyramid)");
  }
  out.format.width = use.resolutionX;
  out.format.height = use.resolutionY;
  out.format.millimetres = use.pixelFormat == ONI_PIXEL_FORMAT_DEPTH_1_MM;
  out.format.unmirror = switch_off_mirroring(raw, live);
  return out;
}

SensorInfo base_info(OniDeviceHandle dev, const FrameFormat& f, OniStreamHandle s) {
  SensorInfo info;
  info.encoding = DepthEncoding::kMillimetres;
  OniDeviceInfo di{};
  if (oniDeviceGetInfo(dev, &di) == ONI_STATUS_OK) {
    const std::string vendor = trimmed(di.vendor), name = trimmed(di.name);
    info.model = vendor.empty() ? name : name.empty() ? vendor : vendor + " " + name;
    info.source = di.uri;
  }
  if (info.model.empty()) info.model = "OpenNI2 device";
  const auto version = [](const OniVersion& v) {
    return std::to_string(v.major) + "." + std::to_string(v.minor) + "." + std::to_string(v.maintenance) + "." +
           std::to_string(v.build);
  };
  info.library_version = version(oniGetVersion());
  char firmware[ONI_MAX_STR] = {};
  int size = sizeof firmware - 1;  // the driver may fill it to the end without a terminator
  if (oniDeviceGetProperty(dev, ONI_DEVICE_PROPERTY_FIRMWARE_VERSION, firmware, &size) == ONI_STATUS_OK) {
    info.firmware = trimmed(firmware);
  }
  OniVersion driver{};
  size = sizeof driver;
  if (oniDeviceGetProperty(dev, ONI_DEVICE_PROPERTY_DRIVER_VERSION, &driver, &size) == ONI_STATUS_OK && size == sizeof driver) {
    info.driver_version = version(driver);
  }
  fill_intrinsics(s, f.width, f.height, info);
  return info;
}

// ---------------------------------------------------------------------------------------------
// A live device.

class LiveSource final : public DepthSource {
 public:
  static Result<std::unique_ptr<DepthSource>> open(const OpenNi2Config& cfg);
  ~LiveSource() override;

  const SensorInfo& info() const override { return info_; }
  Result<std::optional<FrameMeta>> read(std::span<std::uint16_t> raw) override;
  int poll_fd() const override { return ring_->fd(); }
  bool live() const noexcept override { return true; }
  std::uint64_t frames_dropped() const noexcept override {
    return ring_->dropped() + lost_in_openni_.load(std::memory_order_relaxed) + unusable_.load(std::memory_order_relaxed);
  }

  // OpenNI2's callbacks (its stream thread; its device-event thread).
  static void ONI_CALLBACK_TYPE on_new_frame(OniStreamHandle stream, void* cookie);
  static void ONI_CALLBACK_TYPE on_disconnected(const OniDeviceInfo* info, void* cookie);
  static void ONI_CALLBACK_TYPE on_state_changed(const OniDeviceInfo* info, OniDeviceState state, void* cookie);

 private:
  explicit LiveSource(OpenNi2Lease lease) : lease_(std::move(lease)) {}
  void take(const OniFrame& f) noexcept;
  bool is_ours(const OniDeviceInfo* info) const noexcept { return info != nullptr && uri_ == info->uri; }

  OpenNi2Lease lease_;  // first: released last
  std::unique_ptr<LiveFrameRing> ring_;
  DeviceHandle device_;
  StreamHandle stream_;
  OniCallbackHandle frame_cb_ = nullptr, device_cb_ = nullptr;
  OniDeviceCallbacks callbacks_{};
  FrameFormat format_;
  SensorInfo info_;
  std::string uri_;
  bool dummy_ = false;
  bool streaming_ = false;
  Clock::time_point started_;
  int last_index_ = -1;                        // the callback thread's
  std::atomic<std::uint64_t> frames_seen_{0};  // taken by the callback
  std::atomic<std::uint64_t> lost_in_openni_{0}, unusable_{0};
  std::atomic<std::int64_t> last_frame_ns_{0};  // steady clock of the last frame taken
};

Result<std::unique_ptr<DepthSource>> LiveSource::open(const OpenNi2Config& cfg) {
  auto lease = OpenNi2Lease::acquire();
  if (!lease) return std::move(lease).error();
  std::unique_ptr<LiveSource> src(new LiveSource(std::move(*lease)));
  const std::string what = cfg.uri.empty() ? "the first device" : "device '" + cfg.uri + "'";
  OniDeviceHandle dev = nullptr;
  if (oniDeviceOpen(cfg.uri.empty() ? nullptr : cfg.uri.c_str(), &dev) != ONI_STATUS_OK || dev == nullptr) {
    if (dev != nullptr) oniDeviceClose(dev);
    if (cfg.uri.empty()) return oni_fail(ErrorCode::kNotFound, "found no device (" + oni_error() + ")");
    return oni_fail(ErrorCode::kNotFound, "cannot open " + what + ": " + oni_error());
  }
  src->device_.reset(dev);
  OniDeviceInfo di{};
  (void)oniDeviceGetInfo(dev, &di);
  src->uri_ = di.uri;
  // The DummyDevice's stream thread is never joined (see ~LiveSource).
  src->dummy_ = std::strcmp(di.vendor, "Table Tennis") == 0;
  auto st = open_depth_stream(dev, what, true);
  if (!st) return std::move(st).error();
  src->stream_ = std::move(st->stream);
  src->format_ = st->format;
  src->info_ = base_info(dev, src->format_, src->stream_.get());
  char serial[ONI_MAX_STR] = {};
  int size = sizeof serial;
  if (oniDeviceGetProperty(dev, ONI_DEVICE_PROPERTY_SERIAL_NUMBER, serial, &size) == ONI_STATUS_OK && serial[0] != '\0') {
    src->info_.source = std::string(serial, strnlen(serial, sizeof serial));
  }
  auto ring = LiveFrameRing::create(cfg.ring_slots, static_cast<std::size_t>(src->format_.width) *
                                                        static_cast<std::size_t>(src->format_.height));
  if (!ring) return std::move(ring).error();
  src->ring_ = std::move(*ring);
  src->callbacks_.deviceDisconnected = &LiveSource::on_disconnected;
  src->callbacks_.deviceStateChanged = &LiveSource::on_state_changed;
  if (oniRegisterDeviceCallbacks(&src->callbacks_, src.get(), &src->device_cb_) != ONI_STATUS_OK) {
    src->device_cb_ = nullptr;
    return oni_fail(ErrorCode::kIo, what + ": cannot register for disconnection: " + oni_error());
  }
  if (oniStreamRegisterNewFrameCallback(src->stream_.get(), &LiveSource::on_new_frame, src.get(), &src->frame_cb_) !=
      ONI_STATUS_OK) {
    src->frame_cb_ = nullptr;
    return oni_fail(ErrorCode::kIo, what + ": cannot register for frames: " + oni_error());
  }
  src->started_ = Clock::now();
  if (oniStreamStart(src->stream_.get()) != ONI_STATUS_OK) {
    return oni_fail(ErrorCode::kIo, what + ": cannot start the depth stream: " + oni_error());
  }
  src->streaming_ = true;
  return std::unique_ptr<DepthSource>(std::move(src));
}

LiveSource::~LiveSource() {
  if (device_cb_ != nullptr) oniUnregisterDeviceCallbacks(device_cb_);
  if (stream_) {
    if (frame_cb_ != nullptr) oniStreamUnregisterNewFrameCallback(stream_.get(), frame_cb_);
    // DummyDevice (OpenNI2 2.2): its stream thread sets its running flag itself when it starts,
    // and stop() only clears it, without joining. Stopped before it first ran, the thread would
    // run forever; destroyed (or the driver unloaded) while it sleeps between frames, it wakes
    // in freed memory (a crash at OpenNI2's shutdown, seen here). So: let it deliver one frame,
    // stop it, and give it two frame periods to leave its loop before the stream goes.
    // A fixed wait (80 ms, two frame periods) was not enough under load: wait until the
    // process has one thread fewer than before the stop (that thread), bounded.
    if (dummy_ && streaming_) {
      const auto deadline = Clock::now() + std::chrono::milliseconds(1000);
      while (frames_seen_.load() == 0 && Clock::now() < deadline) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    const std::size_t threads_before_stop = dummy_ && streaming_ ? process_thread_count() : 0;
    oniStreamStop(stream_.get());
    if (dummy_ && streaming_) {
      const auto deadline = Clock::now() + std::chrono::milliseconds(2000);
      while (process_thread_count() >= threads_before_stop && Clock::now() < deadline) {
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
      }
    }
    stream_.reset();  // joins OpenNI2's frame thread: no callback after this
  }
  device_.reset();
}

void ONI_CALLBACK_TYPE LiveSource::on_new_frame(OniStreamHandle stream, void* cookie) {
  // Without waiting: a frame is there unless the stream was just stopped.
  int index = 0;
  if (oniWaitForAnyStream(&stream, 1, &index, ONI_TIMEOUT_NONE) != ONI_STATUS_OK) return;
  OniFrame* f = nullptr;
  if (oniStreamReadFrame(stream, &f) != ONI_STATUS_OK || f == nullptr) return;
  static_cast<LiveSource*>(cookie)->take(*f);
  oniFrameRelease(f);
}

void LiveSource::take(const OniFrame& f) noexcept {
  if (last_index_ >= 0 && f.frameIndex > last_index_ + 1) {
    lost_in_openni_.fetch_add(static_cast<std::uint64_t>(f.frameIndex - last_index_ - 1), std::memory_order_relaxed);
  }
  last_index_ = f.frameIndex;
  frames_seen_.fetch_add(1);
  last_frame_ns_.store(std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count(),
                       std::memory_order_relaxed);
  if (!format_.matches(f)) {  // another mode than the one set: not ours to guess
    unusable_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  ring_->push(static_cast<std::uint32_t>(f.timestamp), [&](std::span<std::uint16_t> out) { format_.copy(f, out); });
}

void ONI_CALLBACK_TYPE LiveSource::on_disconnected(const OniDeviceInfo* info, void* cookie) {
  auto* self = static_cast<LiveSource*>(cookie);
  if (self->is_ours(info)) self->ring_->fail("OpenNI2 device " + self->uri_ + " was disconnected");
}

void ONI_CALLBACK_TYPE LiveSource::on_state_changed(const OniDeviceInfo* info, OniDeviceState state, void* cookie) {
  auto* self = static_cast<LiveSource*>(cookie);
  if (state == ONI_DEVICE_STATE_ERROR && self->is_ours(info)) self->ring_->fail("OpenNI2 device " + self->uri_ + " reports an error");
}

Result<std::optional<FrameMeta>> LiveSource::read(std::span<std::uint16_t> raw) {
  if (raw.size() != static_cast<std::size_t>(format_.width) * static_cast<std::size_t>(format_.height)) {
    return make_error(ErrorCode::kInvalidArgument, "OpenNI2: read buffer does not match the frame size");
  }
  auto got = ring_->pop(raw);
  if (!got || got->has_value()) return got;
  // Nothing waits: a sensor that stopped sending is lost too.
  const std::int64_t last_ns = last_frame_ns_.load(std::memory_order_relaxed);
  const Clock::time_point last = last_ns == 0 ? started_ : Clock::time_point(std::chrono::nanoseconds(last_ns));
  const double quiet_s = std::chrono::duration<double>(Clock::now() - last).count();
  if (quiet_s > kOpenNi2StallTimeoutS) {
    char why[160];
    std::snprintf(why, sizeof why, "no frame from OpenNI2 device %s for %.1f s", uri_.c_str(), quiet_s);
    ring_->fail(why);
    return ring_->pop(raw);
  }
  return got;
}

// ---------------------------------------------------------------------------------------------
// An .oni recording.

class OniFileSource final : public DepthSource {
 public:
  static Result<std::unique_ptr<DepthSource>> open(const OpenNi2Config& cfg);
  ~OniFileSource() override;

  const SensorInfo& info() const override { return info_; }
  Result<std::optional<FrameMeta>> read(std::span<std::uint16_t> raw) override;
  std::uint64_t frames_dropped() const noexcept override { return skipped_; }

 private:
  explicit OniFileSource(OpenNi2Lease lease) : lease_(std::move(lease)) {}

  OpenNi2Lease lease_;
  DeviceHandle device_;
  StreamHandle stream_;
  FrameFormat format_;
  SensorInfo info_;
  int frames_in_file_ = 0;  // 0: unknown (a recording that was not closed properly)
  int fps_ = 30;
  bool paced_ = false;
  bool ended_ = false;  // the player started the file again: the recording's end
  std::int64_t emitted_ = 0;
  int last_index_ = 0;
  std::uint64_t first_timestamp_ = 0;
  std::uint64_t skipped_ = 0;
  std::size_t threads_before_open_ = 0;  // the process's, before oniDeviceOpen (see the destructor)
};

Result<std::unique_ptr<DepthSource>> OniFileSource::open(const OpenNi2Config& cfg) {
  const fs::path& path = cfg.oni_file;
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return oni_fail(ErrorCode::kNotFound, "no recording " + path.string() + " (no such file)");
  if (!std::ifstream(path, std::ios::binary)) return oni_fail(ErrorCode::kIo, "cannot read " + path.string());
  auto lease = OpenNi2Lease::acquire();
  if (!lease) return std::move(lease).error();
  std::unique_ptr<OniFileSource> src(new OniFileSource(std::move(*lease)));
  const std::string what = "recording " + path.string();
  OniDeviceHandle dev = nullptr;
  src->threads_before_open_ = process_thread_count();
  if (oniDeviceOpen(path.c_str(), &dev) != ONI_STATUS_OK || dev == nullptr) {
    if (dev != nullptr) oniDeviceClose(dev);
    return oni_fail(ErrorCode::kUnsupported, what + " is not an .oni file OpenNI2 can play (" + oni_error() + ")");
  }
  src->device_.reset(dev);
  // Before the stream exists: the speed, and repeat. -1 is OniFile's manual trigger: the player
  // decodes the next frame only when a reader waits for one. Repeat on, though a recording
  // ends: read() stops after the file's frame count, or when the player starts the file again.
  // Without repeat, OniFile 2.2's player thread spins at the end of the file (its ReadNext
  // returns at once) through its list of streams, which it walks unlocked, and destroying the
  // stream then crashes the player (measured: a 50-frame file opened, read to its end and
  // closed 40 times per run: without repeat 8 of 12 runs crashed, with repeat 0 of 12; closed
  // after 25 frames, without repeat, 0 of 12).
  const OniBool repeat = TRUE;
  const float speed = cfg.oni_paced ? 1.0f : -1.0f;
  if (oniDeviceSetProperty(dev, ONI_DEVICE_PROPERTY_PLAYBACK_REPEAT_ENABLED, &repeat, sizeof repeat) != ONI_STATUS_OK ||
      oniDeviceSetProperty(dev, ONI_DEVICE_PROPERTY_PLAYBACK_SPEED, &speed, sizeof speed) != ONI_STATUS_OK) {
    return oni_fail(ErrorCode::kIo, what + ": cannot set the playback speed and repeat: " + oni_error());
  }
  src->paced_ = cfg.oni_paced;
  auto st = open_depth_stream(dev, what, false);
  if (!st) return std::move(st).error();
  src->stream_ = std::move(st->stream);
  src->format_ = st->format;
  // OniFile 2.2 drops every frame of a stream whose recording has no cropping property
  // (PlayerStream's new-data callback returns when the lookup fails; its assert is compiled
  // out). The Recorder writes that property only if the recorded stream had one: the
  // DummyDevice's has not, a PS1080's has. Refuse such a file rather than wait for nothing.
  OniCropping crop{};
  if (!get_stream_property(src->stream_.get(), ONI_STREAM_PROPERTY_CROPPING, crop)) {
    return oni_fail(ErrorCode::kUnsupported,
                    what + " has no cropping property (recorded from a stream without one, as the DummyDevice's): "
                           "OpenNI2's OniFile player drops every frame of such a recording");
  }
  if (crop.enabled != FALSE) return oni_fail(ErrorCode::kUnsupported, what + " was recorded with cropping on");
  int n = 0;
  if (get_stream_property(src->stream_.get(), ONI_STREAM_PROPERTY_NUMBER_OF_FRAMES, n) && n > 0) src->frames_in_file_ = n;
  OniVideoMode mode{};
  if (get_stream_property(src->stream_.get(), ONI_STREAM_PROPERTY_VIDEO_MODE, mode) && mode.fps > 0) src->fps_ = mode.fps;
  src->info_ = base_info(dev, src->format_, src->stream_.get());
  src->info_.model = "oni";  // OniFile names itself ("oni File"); the recording keeps no device name
  src->info_.source = path.string();
  if (oniStreamStart(src->stream_.get()) != ONI_STATUS_OK) {
    return oni_fail(ErrorCode::kIo, what + ": cannot start playback: " + oni_error());
  }
  return std::unique_ptr<DepthSource>(std::move(src));
}

OniFileSource::~OniFileSource() {
  // The player's thread pushes frames into the stream until the device is closed: with the
  // stream destroyed under it (or, closed first, with the device) it runs into freed memory (a
  // crash inside libOniFile or libOpenNI2 at close, about 1 run in 20 with two suites in
  // parallel: its thread in the player loop, the main thread joining it in the device's
  // close). So first the manual trigger (speed -1: after the frame in hand the player waits
  // for a reader), time for that frame (two frame periods), then stream stopped, destroyed,
  // and the device closed.
  if (device_) {
    const float manual = -1.0f;
    (void)oniDeviceSetProperty(device_.get(), ONI_DEVICE_PROPERTY_PLAYBACK_SPEED, &manual, sizeof manual);
    std::this_thread::sleep_for(std::chrono::milliseconds(70));
  }
  if (stream_) oniStreamStop(stream_.get());
  stream_.reset();
  device_.reset();  // stops the player's thread
  // OniFile 2.2 stops its player thread with a bounded wait and then pthread_cancel, without
  // joining: a thread still asleep in its pacing is cancelled asynchronously and unwinds
  // afterwards. If the last lease shuts OpenNI2 down (dlclose of OniFile) before it has, it
  // unwinds through unloaded code: a crash at shutdown, seen under load. So wait, bounded,
  // until the process has no more threads than before the device was opened.
  const auto deadline = Clock::now() + std::chrono::milliseconds(2000);
  while (threads_before_open_ > 0 && process_thread_count() > threads_before_open_ && Clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

Result<std::optional<FrameMeta>> OniFileSource::read(std::span<std::uint16_t> raw) {
  if (raw.size() != static_cast<std::size_t>(format_.width) * static_cast<std::size_t>(format_.height)) {
    return make_error(ErrorCode::kInvalidArgument, "OpenNI2: read buffer does not match the frame size");
  }
  OniStreamHandle s = stream_.get();
  for (;;) {
    if (ended_ || (frames_in_file_ > 0 && last_index_ >= frames_in_file_)) return std::optional<FrameMeta>{};
    // Paced: the next frame's time is at most a frame period away (plus scheduling); as fast as
    // read: the player decodes one frame per request. Either way 2 s is a stuck player.
    int index = 0;
    if (oniWaitForAnyStream(&s, 1, &index, 2000) != ONI_STATUS_OK) {
      return oni_fail(ErrorCode::kIo, "recording " + info_.source + ": no frame for 2 s after frame " + std::to_string(last_index_) +
                                          (frames_in_file_ > 0 ? " of " + std::to_string(frames_in_file_) : std::string()));
    }
    OniFrame* f = nullptr;
    if (oniStreamReadFrame(s, &f) != ONI_STATUS_OK || f == nullptr) {
      return oni_fail(ErrorCode::kIo, "recording " + info_.source + ": cannot read a frame: " + oni_error());
    }
    if (f->frameIndex <= last_index_) {
      // The player started the file again (it repeats, see open()): the recording's end, for a
      // file without a frame count or, paced, when its last frames were replaced unread.
      if (frames_in_file_ > 0) skipped_ += static_cast<std::uint64_t>(frames_in_file_ - last_index_);
      oniFrameRelease(f);
      ended_ = true;
      return std::optional<FrameMeta>{};
    }
    const bool usable = format_.matches(*f);
    if (usable) format_.copy(*f, raw);
    FrameMeta meta;
    meta.index = emitted_;
    meta.source_index = f->frameIndex - 1;  // OniFile counts frames from 1
    if (emitted_ == 0) first_timestamp_ = f->timestamp;
    meta.time_s = static_cast<double>(f->timestamp - first_timestamp_) * 1e-6;  // microseconds
    meta.timestamp = static_cast<std::uint32_t>(f->timestamp);
    skipped_ += static_cast<std::uint64_t>(f->frameIndex - last_index_ - 1);  // paced: replaced before we read them
    last_index_ = f->frameIndex;
    oniFrameRelease(f);
    if (!usable) {
      ++skipped_;
      continue;
    }
    ++emitted_;
    return std::optional<FrameMeta>{meta};
  }
}

}  // namespace

OpenNi2Lease& OpenNi2Lease::operator=(OpenNi2Lease&& other) noexcept {
  if (this != &other) {
    release();
    held_ = other.held_;
    other.held_ = false;
  }
  return *this;
}

OpenNi2Lease::~OpenNi2Lease() { release(); }

Result<OpenNi2Lease> OpenNi2Lease::acquire() {
  LeaseCount& c = lease_count();
  std::lock_guard lock(c.mu);
  if (!c.initialised && oniInitialize(ONI_API_VERSION) != ONI_STATUS_OK) {
    std::string why = oni_error();
    oniShutdown();  // a failed initialise still counted itself
    return oni_fail(ErrorCode::kIo, "cannot initialise (" + why + ")");
  }
  c.initialised = true;
  ++c.count;
  OpenNi2Lease lease;
  lease.held_ = true;
  return lease;
}

void OpenNi2Lease::release() noexcept {
  if (!held_) return;
  held_ = false;
  LeaseCount& c = lease_count();
  std::lock_guard lock(c.mu);
  // OpenNI2 stays initialised once it was (count 0 only means "no user now"): oniShutdown()
  // unloads the drivers, and OpenNI2 2.2's DummyDevice and OniFile drivers cancel their threads
  // without joining them, so an unload races with a thread still unwinding through the
  // driver's code (crashes seen in fm_test_openni2's cores). The daemon opens a sensor for the
  // life of the process anyway; the process's exit releases what OpenNI2 holds.
  --c.count;
}

Result<std::vector<OpenNi2DeviceInfo>> list_openni2_devices() {
  auto lease = OpenNi2Lease::acquire();
  if (!lease) return std::move(lease).error();
  OniDeviceInfo* list = nullptr;
  int n = 0;
  if (oniGetDeviceList(&list, &n) != ONI_STATUS_OK) return oni_fail(ErrorCode::kIo, "cannot list devices: " + oni_error());
  std::vector<OpenNi2DeviceInfo> out;
  for (int i = 0; i < n; ++i) {
    out.push_back({list[i].uri, trimmed(list[i].vendor), trimmed(list[i].name), list[i].usbVendorId, list[i].usbProductId});
  }
  oniReleaseDeviceList(list);
  return out;
}

std::optional<std::size_t> choose_openni2_depth_mode(std::span<const OpenNi2DepthMode> modes) {
  constexpr double kWantPixels = 640.0 * 480.0;
  std::optional<std::size_t> best;
  auto key = [&](const OpenNi2DepthMode& m) {
    const bool exact = m.width == 640 && m.height == 480 && m.fps == 30 && m.millimetres;
    return std::make_tuple(exact ? 0 : 1, std::fabs(std::log(m.width * static_cast<double>(m.height) / kWantPixels)),
                           std::abs(m.fps - 30), m.millimetres ? 0 : 1);
  };
  for (std::size_t i = 0; i < modes.size(); ++i) {
    const OpenNi2DepthMode& m = modes[i];
    if (m.width <= 0 || m.height <= 0 || m.fps <= 0 || m.width % 4 != 0 || m.height % 4 != 0) continue;
    if (!best || key(m) < key(modes[*best])) best = i;
  }
  return best;
}

Result<std::unique_ptr<DepthSource>> make_openni2_source(const OpenNi2Config& cfg) {
  if (!cfg.oni_file.empty() && !cfg.uri.empty()) {
    return oni_fail(ErrorCode::kInvalidArgument, "give a device URI or an .oni file, not both");
  }
  return cfg.oni_file.empty() ? LiveSource::open(cfg) : OniFileSource::open(cfg);
}

namespace testing {
bool openni2_device_disconnected(DepthSource& source, std::string_view uri) {
  auto* live = dynamic_cast<LiveSource*>(&source);
  if (live == nullptr) return false;
  OniDeviceInfo info{};
  const std::size_t n = std::min(uri.size(), sizeof info.uri - 1);
  std::memcpy(info.uri, uri.data(), n);
  LiveSource::on_disconnected(&info, live);
  return true;
}
}  // namespace testing

}  // namespace fm
