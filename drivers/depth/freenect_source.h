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

}  // namespace fm
