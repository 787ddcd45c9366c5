// Recordings in libfreenect's "fakenect" format (DESIGN.md "Recordings"), so that they replay
// through libfreenect's own fakenect library and a real Kinect's fakenect-record output can be
// read back:
//   INDEX.txt                    one file name per line, in order
//   d-<seconds %f>-<ts %u>.pgm   "P5 640 480 65535\n" + width*height little-endian uint16 raw
//   facemorph.json               sidecar: sensor model, intrinsics, optional ground truth paths
// Files are written atomically; INDEX.txt and the sidecar last, so an interrupted recording has
// no index and is refused rather than replayed half.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "drivers/depth/depth_source.h"

namespace fm {

inline constexpr const char* kSidecarName = "facemorph.json";

struct RecordingSidecar {
  std::string sensor = "kinect1";
  Intrinsics intrinsics;
  std::string sidecar_json_extra = "{}";  // merged into the sidecar object (e.g. ground truth)
};

class FakenectWriter {
 public:
  // Creates dir (which must not hold a recording already).
  static Result<FakenectWriter> create(const std::filesystem::path& dir, const RecordingSidecar& sidecar);

  // Writes one depth frame. Pre: raw.size() == width * height, values <= 2047.
  Status write_depth(std::span<const std::uint16_t> raw, double time_s, std::uint32_t timestamp);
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

// Replays a recording. open() validates INDEX.txt, the sidecar and that every listed frame file
// exists with the exact size; read() then checks each frame's header and values.
class ReplaySource final : public DepthSource {
 public:
  static Result<std::unique_ptr<ReplaySource>> open(const std::filesystem::path& dir);

  const SensorInfo& info() const override { return info_; }
  Result<std::optional<FrameMeta>> read(std::span<std::uint16_t> raw) override;
  std::size_t num_frames() const noexcept { return frames_.size(); }
  const std::string& sidecar_json() const noexcept { return sidecar_text_; }  // for ground truth

 private:
  struct FrameFile {
    std::string path;
    double time_s;
    std::uint32_t timestamp;
  };
  ReplaySource() = default;
  SensorInfo info_;
  std::vector<FrameFile> frames_;
  std::vector<char> buffer_;  // one frame file, reused
  std::size_t next_ = 0;
  std::string sidecar_text_;
};

}  // namespace fm
