#include "drivers/depth/freenect_source.h"

#include <dlfcn.h>
#include <libfreenect.h>
#include <sys/time.h>

#include <atomic>
#include <cstring>
#include <thread>

#include "drivers/depth/live_frame_ring.h"

namespace fm {
namespace {

constexpr int kWidth = 640, kHeight = 480;

struct ContextDeleter {
  void operator()(freenect_context* c) const noexcept { freenect_shutdown(c); }
};
struct DeviceDeleter {
  void operator()(freenect_device* d) const noexcept { freenect_close_device(d); }
};
using ContextPtr = std::unique_ptr<freenect_context, ContextDeleter>;
using DevicePtr = std::unique_ptr<freenect_device, DeviceDeleter>;

class FreenectSource final : public DepthSource {
 public:
  FreenectSource(ContextPtr ctx, DevicePtr dev, std::unique_ptr<LiveFrameRing> ring, SensorInfo info)
      : ctx_(std::move(ctx)), dev_(std::move(dev)), ring_(std::move(ring)), info_(std::move(info)) {}

  ~FreenectSource() override {
    stop_stream();
    // dev_ then ctx_ are released in that order by their deleters (members in reverse order).
  }

  // Sets the stream up; the depth stream and libfreenect's event loop run between
  // start_stream() and stop_stream() (a scan). (fakenect advances its recording on every
  // freenect_process_events call, streaming or not: the loop must not run while idle.)
  Status start(bool use_motor) {
    freenect_set_user(dev_.get(), this);
    freenect_set_depth_callback(dev_.get(), &FreenectSource::on_depth);
    if (freenect_set_depth_mode(dev_.get(), freenect_find_depth_mode(FREENECT_RESOLUTION_MEDIUM, FREENECT_DEPTH_11BIT)) < 0) {
      return make_error(ErrorCode::kIo, "libfreenect: the 640x480 11-bit depth mode was refused");
    }
    if (use_motor) {
      (void)freenect_set_tilt_degs(dev_.get(), 0.0);  // level at start
      (void)freenect_set_led(dev_.get(), LED_GREEN);
    }
    return {};
  }

  Status start_stream() override {
    if (streaming_) return {};
    ring_->clear();
    if (freenect_start_depth(dev_.get()) < 0) return make_error(ErrorCode::kIo, "libfreenect: cannot start the depth stream");
    streaming_ = true;
    running_ = true;
    thread_ = std::thread([this] { usb_loop(); });
    return {};
  }
  void stop_stream() noexcept override {
    if (!streaming_) return;
    running_ = false;
    if (thread_.joinable()) thread_.join();
    freenect_stop_depth(dev_.get());
    streaming_ = false;
  }

  const SensorInfo& info() const override { return info_; }
  Result<std::optional<FrameMeta>> read(std::span<std::uint16_t> raw) override { return ring_->pop(raw); }
  int poll_fd() const override { return ring_->fd(); }
  bool live() const noexcept override { return true; }
  std::uint64_t frames_dropped() const noexcept override { return ring_->dropped(); }

 private:
  // libfreenect's thread: copies the frame, nothing else (STYLE G11).
  static void on_depth(freenect_device* dev, void* depth, std::uint32_t timestamp) {
    auto* self = static_cast<FreenectSource*>(freenect_get_user(dev));
    const auto* src = static_cast<const std::uint16_t*>(depth);
    self->ring_->push(timestamp, [src](std::span<std::uint16_t> dst) {
      std::memcpy(dst.data(), src, dst.size() * sizeof(std::uint16_t));
    });
  }

  void usb_loop() {
    timeval timeout{0, 100000};  // wake up every 100 ms to see running_
    while (running_) {
      const int r = freenect_process_events_timeout(ctx_.get(), &timeout);
      if (r < 0) {
        ring_->fail("libfreenect's event loop failed (" + std::to_string(r) + "): the Kinect was unplugged or the USB link broke");
        return;
      }
    }
  }

  ContextPtr ctx_;
  DevicePtr dev_;
  std::unique_ptr<LiveFrameRing> ring_;
  SensorInfo info_;
  std::atomic<bool> running_{false};
  bool streaming_ = false;
  std::thread thread_;
};

Result<ContextPtr> init_context(bool use_motor) {
  freenect_context* c = nullptr;
  if (freenect_init(&c, nullptr) < 0 || c == nullptr) return make_error(ErrorCode::kIo, "libfreenect: cannot initialise (libusb)");
  ContextPtr ctx(c);
  freenect_set_log_level(c, FREENECT_LOG_ERROR);
  freenect_select_subdevices(c, static_cast<freenect_device_flags>(FREENECT_DEVICE_CAMERA | (use_motor ? FREENECT_DEVICE_MOTOR : 0)));
  return ctx;
}

}  // namespace

int freenect_device_count() noexcept {
  auto ctx = init_context(false);
  return ctx ? freenect_num_devices(ctx->get()) : 0;
}

std::vector<FreenectDeviceInfo> list_freenect_devices() {
  std::vector<FreenectDeviceInfo> out;
  auto ctx = init_context(false);
  if (!ctx) return out;
  const int n = freenect_num_devices(ctx->get());
  for (int i = 0; i < n; ++i) out.push_back(FreenectDeviceInfo{i, {}});
  // Not in fakenect's libfreenect: found at run time, else the devices stay serial-less.
  using ListFn = int (*)(freenect_context*, freenect_device_attributes**);
  using FreeFn = void (*)(freenect_device_attributes*);
  auto* list = reinterpret_cast<ListFn>(dlsym(RTLD_DEFAULT, "freenect_list_device_attributes"));
  auto* free_list = reinterpret_cast<FreeFn>(dlsym(RTLD_DEFAULT, "freenect_free_device_attributes"));
  if (list == nullptr || free_list == nullptr) return out;
  freenect_device_attributes* attrs = nullptr;
  const int m = list(ctx->get(), &attrs);
  if (m >= 0) {
    out.clear();
    int i = 0;
    for (const freenect_device_attributes* a = attrs; a != nullptr; a = a->next, ++i) {
      out.push_back(FreenectDeviceInfo{i, a->camera_serial != nullptr ? a->camera_serial : ""});
    }
  }
  if (attrs != nullptr) free_list(attrs);
  return out;
}

Result<std::unique_ptr<DepthSource>> make_freenect_source(const FreenectConfig& cfg) {
  auto ctx = init_context(cfg.use_motor);
  if (!ctx) return std::move(ctx).error();
  const int n = freenect_num_devices(ctx->get());
  if (n <= 0) return make_error(ErrorCode::kNotFound, "no Kinect v1 found by libfreenect");
  freenect_device* d = nullptr;
  const int r = cfg.serial.empty() ? freenect_open_device(ctx->get(), &d, cfg.index)
                                   : freenect_open_device_by_camera_serial(ctx->get(), &d, cfg.serial.c_str());
  if (r < 0 || d == nullptr) {
    return make_error(ErrorCode::kNotFound, "libfreenect sees " + std::to_string(n) + " Kinect(s) but cannot open " +
                                                (cfg.serial.empty() ? "index " + std::to_string(cfg.index) : "serial " + cfg.serial));
  }
  DevicePtr dev(d);
  auto ring = LiveFrameRing::create(cfg.ring_frames, static_cast<std::size_t>(kWidth) * kHeight);
  if (!ring) return std::move(ring).error();
  SensorInfo info;
  info.model = "kinect1";
  info.encoding = DepthEncoding::kKinectDisparity11;
  info.intrinsics = Intrinsics{};  // the documented Kinect v1 defaults (DESIGN.md)
  info.intrinsics_source = "defaults";
  info.source = cfg.serial.empty() ? "libfreenect device " + std::to_string(cfg.index) : "libfreenect serial " + cfg.serial;
  auto src = std::make_unique<FreenectSource>(std::move(*ctx), std::move(dev), std::move(*ring), std::move(info));
  if (auto s = src->start(cfg.use_motor); !s) return std::move(s).error();
  return std::unique_ptr<DepthSource>(std::move(src));
}

}  // namespace fm
