// Recordings in libfreenect's "fakenect" format (DESIGN.md "Recordings"), so that they replay
// through libfreenect's own fakenect library and a real Kinect's fakenect-record output can be
// read back:
//   INDEX.txt                    one file name per line, in order
//   d-<seconds %f>-<ts %u>.pgm   "P5 640 480 65535\n" + width*height little-endian uint16 raw
//   a-<seconds>-<ts>.dump        fakenect-record: a freenect_raw_tilt_state (int16 accelerometer
//                                x, y, z counts, 819 per g; int8 tilt angle; status)
//   r-<seconds>-<ts>.ppm         fakenect-record: RGB frames ("P6 640 480 255\n"), not used
//   facemorph.json               our sidecar (optional): sensor model, intrinsics, ground truth
//                                paths, "depth_format": "raw11" (libfreenect's 11-bit disparity,
//                                2047 = no data; the default without a sidecar) or "mm"
//                                (millimetres as OpenNI2 gives them, 0 = no data; the same
//                                "P5 W H 65535" files). Only our reader knows "mm": libfreenect's
//                                fakenect would replay such a recording as disparity.
// Our writer writes files atomically, INDEX.txt and the sidecar last, so an interrupted recording
// has no index and is refused rather than replayed half. fakenect-record writes each index line
// before its file, so a real recording may list a file that is missing or cut short: the reader
// skips such frames (and duplicated or out-of-order ones) and counts them.
#pragma once

#include <array>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "drivers/depth/depth_source.h"

namespace fm {

inline constexpr const char* kSidecarName = "facemorph.json";

struct RecordingSidecar {
  std::string sensor = "kinect1";
  Intrinsics intrinsics;
  DepthEncoding encoding = DepthEncoding::kKinectDisparity11;  // "depth_format": raw11 | mm
  std::string sidecar_json_extra = "{}";  // merged into the sidecar object (e.g. ground truth)
  bool write = true;  // false: no facemorph.json, exactly as fakenect-record writes a recording
};

// The Kinect v1 accelerometer (freenect_raw_tilt_state): counts per g.
inline constexpr double kKinectAccelCountsPerG = 819.0;

// The accelerometer counts a Kinect v1 at rest reads for gravity `gravity_cam` (unit vector in
// the depth camera's frame, x right, y down, z forward): the specific force in the
// accelerometer's frame (y up, x left, z forward), 819 counts per g, rounded. A level sensor
// reads (0, 819, 0). ReplaySource inverts it.
std::array<std::int16_t, 3> kinect_accel_counts(const Vec3& gravity_cam);

class FakenectWriter {
 public:
  // Creates dir (which must not hold a recording already). Errors: kInvalidArgument for a
  // millimetre recording without its sidecar (write false: fakenect-record's format is
  // disparity only, and a reader would take the millimetres for disparities).
  static Result<FakenectWriter> create(const std::filesystem::path& dir, const RecordingSidecar& sidecar);

  // Writes one depth frame in the sidecar's encoding. Pre: raw.size() == width * height;
  // disparity values <= 2047 (kInvalidArgument otherwise; millimetres: any value).
  Status write_depth(std::span<const std::uint16_t> raw, double time_s, std::uint32_t timestamp);
  // As fakenect-record does: one accelerometer dump (a 12-byte freenect_raw_tilt_state:
  // int16 x, y, z counts, int8 tilt angle in half degrees, pad, int32 status 0) ...
  Status write_accel(const std::array<std::int16_t, 3>& counts, double time_s, std::uint32_t timestamp);
  // ... and one RGB frame ("P6 W H 255\n" + W*H*3 bytes). Pre: rgb.size() == 3 * width * height.
  Status write_rgb(std::span<const std::uint8_t> rgb, double time_s, std::uint32_t timestamp);
  // Writes INDEX.txt and the sidecar; the recording is complete only after this.
  Status finish();

  const std::filesystem::path& dir() const noexcept { return dir_; }

 private:
  FakenectWriter(std::filesystem::path dir, RecordingSidecar sidecar);
  std::filesystem::path dir_;
  RecordingSidecar sidecar_;
  std::vector<std::string> index_;
  std::string buffer_;  // one encoded frame, reused
};

// The bytes of one frame file as written (header + little-endian samples).
std::string encode_pgm_frame(std::span<const std::uint16_t> raw, int width, int height);

struct ReplayOptions {
  // A calibrated sensor's intrinsics: override the sidecar's and the defaults.
  std::optional<Intrinsics> intrinsics;
};

// What the reader found in a recording (for the profile and the user's notice).
struct ReplayReport {
  bool has_sidecar = false;
  std::string intrinsics_source;  // "sidecar" | "defaults" | "given"
  int depth_listed = 0, rgb_listed = 0, accel_listed = 0, other_listed = 0;
  // Depth frames left out, and why (a real recording may have any of these).
  int skipped_missing = 0, skipped_truncated = 0, skipped_duplicate = 0, skipped_out_of_order = 0;
  int skipped_unreadable = 0;  // at read(): cut short, a bad header or (disparity) values beyond 11 bits
  // Frames the sensor dropped, seen as gaps in the depth time stamps (> 1.5 frame periods).
  int gaps = 0, frames_lost_in_gaps = 0;
  int accel_samples = 0, accel_unreadable = 0;
  int skipped() const noexcept {
    return skipped_missing + skipped_truncated + skipped_duplicate + skipped_out_of_order + skipped_unreadable;
  }
};

// Parses an intrinsics file: {"fx","fy","cx","cy","width","height"} or a sidecar holding them
// under "intrinsics". Width and height must be multiples of 4 (the pyramid's levels).
Result<Intrinsics> read_intrinsics_file(const std::filesystem::path& path);

// The same from text in memory (read_intrinsics_file's parser; the fuzz target's entry point).
Result<Intrinsics> parse_intrinsics_json(std::string_view text);

// The object read_intrinsics_file reads ({"fx","fy","cx","cy","width","height"}): what the
// sidecar, `facemorph calibrate` and the board's ground truth write.
nlohmann::ordered_json intrinsics_to_json(const Intrinsics& K);

// A sidecar's text (facemorph.json, as ReplaySource::open reads it) over `info`: "sensor"
// (string, required), "intrinsics" (as read_intrinsics_file), "depth_format" (optional).
// Errors: kParse (not a JSON object, missing or ill-typed key, intrinsics out of range),
// kUnsupported (an unknown depth_format, a size that is not a multiple of 4).
Status parse_sidecar_json(std::string_view text, SensorInfo& info);

// Replays a recording. open() reads INDEX.txt, the sidecar if there is one (else the Kinect v1
// defaults of DESIGN.md, report().has_sidecar false: callers say so in one line) with its
// depth_format (info().encoding: kKinectDisparity11 for "raw11" or none, kMillimetres for "mm";
// another value is kUnsupported), the
// accelerometer dumps (their mean is info().gravity_cam), and keeps the depth frames whose file
// exists with the exact size, skipping (and counting) missing, truncated, duplicated (same
// sensor time stamp) and out-of-order ones; nothing usable left is an error. read() checks
// each frame's header and (disparity: 11-bit) values and skips (and counts) a bad one. Time stamps are made
// relative to the first kept frame.
class ReplaySource final : public DepthSource {
 public:
  static Result<std::unique_ptr<ReplaySource>> open(const std::filesystem::path& dir, const ReplayOptions& options = {});

  const SensorInfo& info() const override { return info_; }
  Result<std::optional<FrameMeta>> read(std::span<std::uint16_t> raw) override;
  std::size_t num_frames() const noexcept { return frames_.size(); }
  const std::string& sidecar_json() const noexcept { return sidecar_text_; }  // for ground truth; "" without one
  const ReplayReport& report() const noexcept { return report_; }

 private:
  struct FrameFile {
    std::string path;
    double time_s;
    std::uint32_t timestamp;
    std::int64_t listed;  // place among the listed depth frames
  };
  ReplaySource() = default;
  bool decode(const FrameFile& f, std::span<std::uint16_t> raw);
  SensorInfo info_;
  std::vector<FrameFile> frames_;
  std::vector<char> buffer_;  // one frame file, reused
  std::size_t next_ = 0;
  std::int64_t emitted_ = 0;
  std::string sidecar_text_;
  ReplayReport report_;
};

}  // namespace fm
