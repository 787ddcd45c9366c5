// The daemon's sensor, chosen by the `sensor` setting:
//   replay:DIR        a fakenect recording (DIR/INDEX.txt), replayed from its first frame for
//                     every scan; or a folder of recordings (DIR/*/INDEX.txt), one per scan in
//                     name order, starting again after the last.
//   freenect[:SERIAL] a Kinect v1 through libfreenect (live), by camera serial or the first one.
//   openni2[:URI]     an OpenNI2 device (Asus Xtion, PrimeSense, Orbbec; live, millimetres), by
//                     URI (as OpenNI2 lists it; "Dummy" = its DummyDevice) or the first one.
//   oni:FILE          an OpenNI2 .oni recording played through OpenNI2's OniFile driver, from
//                     its first frame for every scan (a recording, like replay:).
//   auto              not yet (issue 17 section 3): an error that says so.
// A live sensor is opened at start; if it is absent or lost, the daemon runs on without it
// ("no sensor"), and the service retries every few seconds (try_open). An OpenNI2 device
// absent at start is assumed 640x480 millimetres with the PS1080's nominal field of view
// (58 x 45 degrees) unless `intrinsics` is given; one that turns up with another format is
// refused with a message saying so (the scan buffers are sized once).
// Every recording of a folder must have the frame size, encoding and intrinsics of the first:
// the scan buffers are sized for it once, at start.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "algo/core/result.h"
#include "drivers/depth/depth_source.h"
#include "drivers/depth/fakenect_recording.h"

namespace fm::daemon {

class SensorManager {
 public:
  // Checks the spec; reads the first recording's format, or tries the live sensor (its
  // absence is not an error: available() false, last_error() says why).
  // intrinsics_file: a calibrated sensor's ("" = the recording's own or the defaults).
  static Result<SensorManager> open(const std::string& spec, const std::string& intrinsics_file = {});

  const std::string& spec() const noexcept { return spec_; }
  // "libfreenect" | "OpenNI2" | "recording" (replay:) | "OpenNI2 OniFile" (oni:).
  const char* library() const noexcept;
  bool is_live() const noexcept { return live_; }
  // The format every scan's frames have (a live sensor's, even while it is absent: the
  // Kinect v1's 640x480 disparity and default intrinsics).
  const SensorInfo& info() const noexcept { return info_; }

  // Live: the open sensor, or nullptr.
  DepthSource* live_source() noexcept { return current_ && live_ ? current_.get() : nullptr; }
  const DepthSource* live_source() const noexcept { return current_ && live_ ? current_.get() : nullptr; }
  bool available() const noexcept { return !live_ || current_ != nullptr; }
  const std::string& last_error() const noexcept { return last_error_; }
  // Live: opens the sensor if it is closed. Errors: why it cannot be opened (kept in last_error()).
  Status try_open();
  // Live: the sensor failed or vanished; it is closed until try_open() succeeds.
  void lost(const std::string& why);

  // The source for the next scan (a replay restarts; the next recording of a folder; the live
  // sensor). Errors: the recording's own; kInvalidArgument if its format differs from
  // info(); kNotFound "no sensor: ..." for an absent live sensor.
  Result<DepthSource*> begin_scan();
  void end_scan() noexcept {
    if (!live_) current_.reset();
  }

 private:
  enum class Kind : std::uint8_t { kReplay, kOni, kFreenect, kOpenNi2 };
  Result<std::unique_ptr<DepthSource>> open_live() const;
  // A source's frames can go into the scan buffers sized for info().
  bool fits(const SensorInfo& got) const;
  Result<std::unique_ptr<DepthSource>> open_recording(const std::filesystem::path& path) const;

  std::string spec_;
  Kind kind_ = Kind::kReplay;
  bool live_ = false;
  std::vector<std::filesystem::path> recordings_;
  std::size_t next_ = 0;
  SensorInfo info_;
  ReplayOptions replay_;
  std::string serial_;  // freenect: the camera serial; openni2: the device URI ("" = the first)
  std::string last_error_;
  std::unique_ptr<DepthSource> current_;
};

}  // namespace fm::daemon
