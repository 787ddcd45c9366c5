// Depth through OpenNI2 (Debian's libopenni2 2.2): Asus Xtion, PrimeSense Carmine, Orbbec
// sensors (the PS1080 and PSLink drivers), and playback of OpenNI2's own .oni recordings (the
// OniFile driver). Frames are millimetres (DepthEncoding::kMillimetres, 0 = no data).
//
// Two kinds of source (DepthSource, depth_source.h):
//  - a live device (OpenNi2Config::uri): live() true. OpenNI2's stream thread calls our frame
//    callback, which only copies the frame into a LiveFrameRing (ring_slots frames allocated at
//    open) and signals poll_fd(). read() gives the oldest waiting frame, nullopt when none waits.
//    frames_dropped() = frames overwritten in the ring + frames OpenNI2 itself replaced before
//    the callback read them (its one-frame holder; seen as gaps in the frame index). read()
//    errors with kIo "sensor lost: ..." once OpenNI2 reports the device disconnected or in
//    error, or when no frame came for kOpenNi2StallTimeoutS (read() must be called now and then
//    for that: the daemon's frame timer or housekeeping).
//  - an .oni recording (OpenNi2Config::oni_file): live() false, a recording like ReplaySource:
//    read() is synchronous (it waits for the player's next frame), poll_fd() -1, and returns
//    nullopt after the recording's last frame (a recording's end ends a capture; it is not an
//    unplugged sensor). Repeat is off. As fast as read (the default): OniFile's manual-trigger
//    speed, so read() pulls exactly the next frame, none is skipped, and the caller paces (the
//    daemon's frame timer). Paced: OniFile plays at the recording's own speed and read() waits
//    for the next frame's time; frames the caller was late for are replaced inside OpenNI2 and
//    counted in frames_dropped().
//
// Intrinsics: from the stream's fields of view, fx = w / (2 tan(hfov / 2)), fy = h / (2 tan(vfov
// / 2)), cx = (w - 1) / 2, cy = (h - 1) / 2 (intrinsics_source "device"). Why (w - 1) / 2: our
// pixels have their centres at integer coordinates (algo/core/camera.h), so a w-pixel image
// spans u in [-0.5, w - 0.5] and the optical axis of a symmetric field of view is at (w - 1) / 2;
// OpenNI2's own CoordinateConverter uses w / 2 (it takes the pixel index as the pixel's left
// edge), half a pixel away: about 0.7 mm sideways at 0.8 m, a rigid shift of the whole cloud
// that no measurement sees. A device or recording that reports no field of view (the
// DummyDevice does not) gets the PS1080's nominal 58 x 45 degrees (intrinsics_source
// "defaults"). OpenNI2 has no accelerometer API: gravity_cam stays empty.
//
// Mode: PIXEL_FORMAT_DEPTH_1_MM at 640x480, 30 Hz when the device offers it, otherwise its
// closest mode (choose_openni2_depth_mode); 100 um depth is accepted and converted. Mirroring is
// switched off; a device (or recording) that mirrors and cannot be told not to is un-mirrored
// in the copy.
//
// Process-wide state: OpenNI2 is initialised once per process (OpenNi2Lease, counted; it is
// never shut down before the process exits, see OpenNi2Lease), so several sources, the tests and an enumeration can coexist. OpenNI2
// finds its drivers in OpenNI2/Drivers beside libOpenNI2.so (Debian: /usr/lib/<multiarch>/
// OpenNI2/Drivers, package libopenni2-0) and reads /etc/openni2/OpenNI.ini.
//
// Thread-safety: one thread uses a source (read, info); OpenNI2's threads only touch the ring
// and atomics. Creating and destroying sources and leases is safe from any thread.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "algo/core/result.h"
#include "drivers/depth/depth_source.h"

namespace fm {

// A live source reports "sensor lost" when no frame came for this long.
inline constexpr double kOpenNi2StallTimeoutS = 2.0;
// The depth field of view assumed when the device reports none (PS1080 nominal, degrees).
inline constexpr double kOpenNi2DefaultHfovDeg = 58.0, kOpenNi2DefaultVfovDeg = 45.0;

// The intrinsics of a w x h depth image with these fields of view (radians), as the header
// says: fx = w / (2 tan(hfov / 2)), cx = (w - 1) / 2. Pure.
Intrinsics openni2_intrinsics_from_fov(int w, int h, double hfov_rad, double vfov_rad);
// The same for the nominal kOpenNi2DefaultHfovDeg x kOpenNi2DefaultVfovDeg.
Intrinsics openni2_default_intrinsics(int w, int h);

struct OpenNi2Config {
  // A live device: "" = the first device OpenNI2 lists; "Dummy" = the DummyDevice driver's test
  // device (320x240); otherwise a URI as list_openni2_devices() gives it (PS1080:
  // "1d27/0601@1/4", the USB ids and bus address).
  std::string uri;
  // Set: play this .oni recording instead (uri must then be empty).
  std::filesystem::path oni_file;
  int ring_slots = 4;       // live: frames the ring holds (>= 2)
  bool oni_paced = false;   // .oni: at the recording's speed (true) or as fast as read (false)
};

// Opens the device or recording and starts its depth stream (live: frames start arriving).
// Errors, one line each:
//  kInvalidArgument  both uri and oni_file given
//  kNotFound         no such device ("" and none plugged in: "OpenNI2 found no device"), or no
//                    such .oni file
//  kUnsupported      no depth stream, no millimetre mode, a size not divisible by 4, or an .oni
//                    that OniFile cannot play (one recorded from a stream without the cropping
//                    property, as the DummyDevice's: OniFile 2.2 drops every frame of it)
//  kIo               OpenNI2 failed (initialise, open, start: its own message), no eventfd
Result<std::unique_ptr<DepthSource>> make_openni2_source(const OpenNi2Config& cfg);

// OpenNI2's process-wide initialisation, shared and counted: the first lease initialises; the
// last one released leaves OpenNI2 initialised (its drivers loaded) until the process exits,
// because OpenNI2 2.2's drivers do not join their threads before an unload. Move-only.
class OpenNi2Lease {
 public:
  // Errors: kIo (OpenNI2 cannot initialise: no drivers found, its message).
  static Result<OpenNi2Lease> acquire();
  OpenNi2Lease(OpenNi2Lease&& other) noexcept : held_(other.held_) { other.held_ = false; }
  OpenNi2Lease& operator=(OpenNi2Lease&& other) noexcept;
  OpenNi2Lease(const OpenNi2Lease&) = delete;
  OpenNi2Lease& operator=(const OpenNi2Lease&) = delete;
  ~OpenNi2Lease();

 private:
  OpenNi2Lease() = default;
  void release() noexcept;
  bool held_ = false;
};

// The devices OpenNI2 lists now (plugged in and supported by a driver; the DummyDevice and
// .oni files are never listed). Errors: OpenNi2Lease::acquire's.
struct OpenNi2DeviceInfo {
  std::string uri, vendor, name;
  std::uint16_t usb_vendor_id = 0, usb_product_id = 0;
};
Result<std::vector<OpenNi2DeviceInfo>> list_openni2_devices();

// A depth mode a device offers. millimetres: PIXEL_FORMAT_DEPTH_1_MM (else DEPTH_100_UM).
struct OpenNi2DepthMode {
  int width = 0, height = 0, fps = 0;
  bool millimetres = true;
};
// The mode to use: 640x480 at 30 Hz in millimetres if offered; else the closest by pixel count
// (ratio to 640x480), then frame rate (to 30), then millimetres before 100 um. Only sizes
// divisible by 4 (the depth pyramid). nullopt when none qualifies. Pure, O(#modes).
std::optional<std::size_t> choose_openni2_depth_mode(std::span<const OpenNi2DepthMode> modes);

namespace testing {
// Test seam: runs the live source's device-disconnected handler exactly as OpenNI2's callback
// would for a device with this URI (the DummyDevice cannot be unplugged). Returns false if
// `source` is not a live OpenNI2 source.
bool openni2_device_disconnected(DepthSource& source, std::string_view uri);
}  // namespace testing

}  // namespace fm
