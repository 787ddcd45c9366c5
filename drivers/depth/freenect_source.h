// The Kinect v1 through libfreenect (Debian 0.5.7), a live DepthSource (depth_source.h):
// depth only (FREENECT_DEPTH_11BIT, 640x480, 30 Hz; the camera subdevice, and the motor only
// when asked for its LED and tilt), the device chosen by camera serial or index, libfreenect's
// USB event loop on a thread of its own that only copies each frame into a LiveFrameRing and
// signals its eventfd. A USB error from the event loop ends the source ("sensor lost").
// Works unchanged under libfreenect's fakenect build (LD_LIBRARY_PATH=<libdir>/fakenect,
// FAKENECT_PATH=recording), which is how the tests drive it.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "drivers/depth/depth_source.h"

namespace fm {

struct FreenectConfig {
  std::string serial;      // camera serial; "" = by index
  int index = 0;           // among the Kinects libfreenect sees
  int ring_frames = 4;     // frames the ring holds before the oldest is overwritten
  bool use_motor = false;  // also open the motor subdevice: level the tilt at start, LED green
};

// Errors: kNotFound (no Kinect, or none with that serial/index: the message says how many
// libfreenect sees), kIo (libfreenect could not be initialised or the stream started).
Result<std::unique_ptr<DepthSource>> make_freenect_source(const FreenectConfig& cfg);

// Kinects libfreenect sees now (0 if it cannot be initialised).
int freenect_device_count() noexcept;

// A Kinect libfreenect sees: its index and camera serial (freenect_list_device_attributes).
// The serial is empty when the library gives none: libfreenect's fakenect build has no
// freenect_list_device_attributes (it is looked up at run time, so that the same binary runs
// under it), and lists its one recording by index only.
struct FreenectDeviceInfo {
  int index = 0;
  std::string camera_serial;
};
// The Kinects libfreenect sees now, in its order (empty if it cannot be initialised).
std::vector<FreenectDeviceInfo> list_freenect_devices();

}  // namespace fm
