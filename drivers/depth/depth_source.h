// A depth sensor or a recording, behind one small interface (STYLE G11). Frames are uint16
// samples in info().encoding, row-major, width x height of info(): libfreenect's raw 11-bit
// disparity (kKinectNoData = no data) for the Kinect v1 and its recordings, millimetres (0 = no
// data) for OpenNI2 devices.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>

#include "algo/core/camera.h"
#include "algo/core/result.h"

namespace fm {

struct SensorInfo {
  std::string model;       // "kinect1", ...
  Intrinsics intrinsics;   // of the depth image
  DepthEncoding encoding = DepthEncoding::kKinectDisparity11;
  std::string intrinsics_source = "defaults";  // "defaults" | "sidecar" | "given" | "device"
  std::string source;      // device serial or recording path
  // Versions, "" where not given: the vendor library's ("2.2.0.33" for OpenNI2; libfreenect
  // 0.5.7 has no call that tells its own), the device's firmware and its driver's (OpenNI2's
  // FIRMWARE_VERSION and DRIVER_VERSION properties, when the driver answers them; libfreenect
  // reads neither from a Kinect v1).
  std::string library_version, firmware, driver_version;
  // Gravity in the depth camera's frame (unit vector, x right, y down, z forward) from the
  // sensor's accelerometer, when it has one: the sensor's tilt.
  std::optional<Vec3> gravity_cam;
};

struct FrameMeta {
  std::int64_t index = 0;       // 0-based frame number
  std::int64_t source_index = 0;  // a recording's: the frame's place among its listed depth frames
                                  // (skipped ones leave holes; ground truth is per listed frame)
  double time_s = 0.0;          // seconds since the start of the stream
  std::uint32_t timestamp = 0;  // the sensor's own counter
};

// Two kinds of source behind one interface:
//  - a recording (live() false): read() gives the next frame, std::nullopt at its end;
//    poll_fd() is -1 (a frame is always ready).
//  - a live sensor (live() true; freenect, openni2): the vendor library's thread copies each
//    frame into a small fixed ring and signals poll_fd() (an eventfd, for the daemon's epoll);
//    read() gives the oldest waiting frame, std::nullopt when none waits yet; when the ring is
//    full the oldest frame is overwritten and counted in frames_dropped(). A sensor that fails
//    or is unplugged makes read() return an error (kIo, "sensor lost: ..."); the source is then
//    finished and the owner opens a new one when the sensor is back.
class DepthSource {
 public:
  virtual ~DepthSource() = default;
  virtual const SensorInfo& info() const = 0;
  // Fills raw (width*height values) with the next frame. Pre: raw.size() == width * height.
  // Allocates nothing per frame.
  [[nodiscard]] virtual Result<std::optional<FrameMeta>> read(std::span<std::uint16_t> raw) = 0;
  virtual int poll_fd() const { return -1; }  // for the daemon's epoll; -1 = always ready
  virtual bool live() const noexcept { return false; }
  virtual std::uint64_t frames_dropped() const noexcept { return 0; }  // overwritten before read()
  // A live sensor streams only between start_stream() and stop_stream() (a scan): no USB
  // traffic or CPU spent while the appliance waits. Recordings ignore both.
  [[nodiscard]] virtual Status start_stream() { return {}; }
  virtual void stop_stream() noexcept {}
};

}  // namespace fm
