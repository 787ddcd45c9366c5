// The daemon's sensor, chosen by the `sensor` setting. What this build can open:
//   replay:DIR  a fakenect recording (DIR/INDEX.txt), replayed from its first frame for every
//               scan; or a folder of recordings (DIR/*/INDEX.txt), one per scan in name order,
//               starting again after the last.
//   freenect, openni2, auto: the live drivers (Kinect v1, Xtion/Orbbec) are not built yet
//               (issue 17); opening them is an error that says so.
// Every recording of a folder must have the frame size, encoding and intrinsics of the first:
// the scan buffers are sized for it once, at start.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "algo/core/result.h"
#include "drivers/depth/depth_source.h"
#include "drivers/depth/fakenect_recording.h"

namespace fm::daemon {

class SensorManager {
 public:
  // Checks the spec and reads the first recording's format (for the buffers' sizes).
  // intrinsics_file: a calibrated sensor's ("" = the recording's own or the defaults).
  static Result<SensorManager> open(const std::string& spec, const std::string& intrinsics_file = {});

  // The format every scan's frames have.
  const SensorInfo& info() const noexcept { return info_; }
  const std::string& spec() const noexcept { return spec_; }

  // The source for the next scan (a replay restarts; the next recording of a folder).
  // Errors: the recording's own, or kInvalidArgument if its format differs from info().
  Result<DepthSource*> begin_scan();
  void end_scan() noexcept { current_.reset(); }

 private:
  std::string spec_;
  std::vector<std::filesystem::path> recordings_;
  std::size_t next_ = 0;
  SensorInfo info_;
  ReplayOptions replay_;
  std::unique_ptr<DepthSource> current_;
};

}  // namespace fm::daemon
