// The daemon's sensor, chosen by the `sensor` setting:
//   replay:DIR        a fakenect recording (DIR/INDEX.txt), replayed from its first frame for
//                     every scan; or a folder of recordings (DIR/*/INDEX.txt), one per scan in
//                     name order, starting again after the last.
//   freenect[:SERIAL] a Kinect v1 through libfreenect (live), by camera serial or the first one.
//   openni2[:URI]     an OpenNI2 device (Asus Xtion, PrimeSense, Orbbec; live, millimetres), by
//                     URI (as OpenNI2 lists it; "Dummy" = its DummyDevice) or the first one.
//   oni:FILE          an OpenNI2 .oni recording played through OpenNI2's OniFile driver, from
//                     its first frame for every scan (a recording, like replay:).
//   auto[:SERIAL]     (the default) whichever live sensor is plugged in: at start, and on every
//                     retry while none is open, both libraries are enumerated (libfreenect's
//                     Kinects with their camera serials, OpenNI2's devices with URI, vendor, name
//                     and USB ids) and the first of auto_candidates() that opens is taken: the
//                     one whose serial or URI is SERIAL, else the first Kinect, else the first
//                     OpenNI2 device (SERIAL that neither library lists is also tried as an
//                     OpenNI2 URI, first: OpenNI2 opens some devices by URI only, its
//                     DummyDevice "Dummy"). Nothing at start: the Kinect v1's format is assumed
//                     (640x480 disparity, its default intrinsics or the given ones), so a Kinect
//                     plugged in later is taken; an OpenNI2 device plugged in later is refused
//                     with a message saying so (millimetres, another field of view: the scan
//                     pipeline is set up once, at start, for one encoding and intrinsics), and
//                     facemorphd must be restarted with it plugged in. Likewise once a device of
//                     one kind was taken, only a device with the same format replaces it after a
//                     loss. status says what was found (auto_seen(), auto_chosen()).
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
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "algo/core/result.h"
#include "drivers/depth/depth_source.h"
#include "drivers/depth/fakenect_recording.h"

namespace fm::daemon {

// A live sensor one of the libraries lists (sensor=auto).
struct SeenDevice {
  enum class Library : std::uint8_t { kFreenect, kOpenNi2 };
  Library library = Library::kFreenect;
  std::string model;  // "Kinect v1"; OpenNI2: its vendor and name ("PrimeSense PS1080")
  std::string id;     // libfreenect: the camera serial ("" when it gives none: fakenect); OpenNI2: the URI
  int index = 0;      // libfreenect: its index
  std::uint16_t usb_vendor_id = 0, usb_product_id = 0;  // OpenNI2's; 0 = not given
  bool listed = true;  // false: auto's SERIAL, listed by neither library, tried as an OpenNI2 URI
};
const char* library_name(SeenDevice::Library l) noexcept;

// The order in which auto tries the devices seen (libfreenect's, then OpenNI2's, each in its
// library's order): those whose id is `preferred` first (none listed and `preferred` not empty:
// an unlisted OpenNI2 candidate with that URI instead), then the other Kinects, then the other
// OpenNI2 devices. Pure.
std::vector<SeenDevice> auto_candidates(std::span<const SeenDevice> seen, std::string_view preferred);

// At most this many devices of the last enumeration are kept for status.
inline constexpr std::size_t kAutoSeenMax = 4;

class SensorManager {
 public:
  // Checks the spec; reads the first recording's format, or tries the live sensor (its
  // absence is not an error: available() false, last_error() says why).
  // intrinsics_file: a calibrated sensor's ("" = the recording's own or the defaults).
  static Result<SensorManager> open(const std::string& spec, const std::string& intrinsics_file = {});

  const std::string& spec() const noexcept { return spec_; }
  // "libfreenect" | "OpenNI2" | "recording" (replay:) | "OpenNI2 OniFile" (oni:). auto: the
  // library of the device taken, or of the format assumed (libfreenect) while none was.
  const char* library() const noexcept;
  bool is_auto() const noexcept { return auto_; }
  const std::string& auto_preferred() const noexcept { return preferred_; }
  // auto: the devices the last enumeration saw (at most kAutoSeenMax), how many it saw, and
  // the device taken last (kept after a loss; nullopt before any).
  std::span<const SeenDevice> auto_seen() const noexcept { return seen_; }
  std::size_t auto_seen_total() const noexcept { return seen_total_; }
  const std::optional<SeenDevice>& auto_chosen() const noexcept { return chosen_; }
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
  // auto: enumerates both libraries into seen_; tries the candidates; opens the first that fits.
  std::vector<SeenDevice> enumerate();
  Status open_auto(bool at_start);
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
  bool auto_ = false;
  std::string preferred_;  // auto:SERIAL
  std::vector<SeenDevice> seen_;
  std::size_t seen_total_ = 0;
  std::optional<SeenDevice> chosen_;
};

}  // namespace fm::daemon
