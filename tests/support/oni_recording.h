// .oni recordings for tests, written by OpenNI2's own Recorder from its DummyDevice's depth
// stream (320x240 millimetres, URI "Dummy"), and the one patch that makes OniFile 2.2 play them
// (see inspect_oni); and .oni recordings of any millimetre frames (a simulated head), written
// record by record as that Recorder writes them (write_oni). Used by the OpenNI2 source's suite
// and the daemon's end-to-end suite.
// Reports failures through GoogleTest (EXPECT_*): test code only.
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <vector>

#include "algo/core/camera.h"

namespace fm::test {

inline constexpr int kDummyW = 320, kDummyH = 240;
inline constexpr std::uint32_t kDummyPeriodUs = 33000;  // the DummyDevice stamps frame k with k * 33000 us

struct Original {
  std::uint64_t timestamp;
  std::vector<std::uint16_t> samples;
};

// Records about `frames` Dummy frames into `path` with openni::Recorder (lossless 16z codec);
// returns every frame the stream gave meanwhile (a few before and after the recorded ones).
std::vector<Original> record_dummy(const std::filesystem::path& path, std::size_t frames);

struct OniPatch {
  int data_records = 0;
  bool patched = false;
};

// Counts the depth frames (NEW_DATA records) and, if `add_cropping`, replaces the recording's
// "xnIsGenerating" property (an OpenNI 1.x leftover that OniFile ignores) by an "xnCropping"
// property saying cropping off: the record a PS1080 stream's recording has and a Dummy
// stream's lacks, without which OniFile 2.2 drops every frame. Both records are 59 bytes, so
// no offset in the file (seek table, undo positions) moves.
OniPatch inspect_oni(const std::filesystem::path& path, bool add_cropping);

// Writes `frames` (each K.width x K.height millimetre samples, 0 = no data) as one depth stream
// of an .oni file, the records in the order and layout OpenNI2 2.2's Recorder gives a PS1080
// depth stream (node, its properties with the cropping record OniFile needs, state ready, data
// begin, one NEW_DATA record per frame stamped timestamps_us[k] and numbered from 1, node
// removed, seek table, end), with two differences: the frames are uncompressed (codec "NONE",
// which OniFile plays as it plays 16z) and the stream has a field of view (xnFOV, which OniFile
// reports as ONI_STREAM_PROPERTY_HORIZONTAL/VERTICAL_FOV) from K's focal lengths. The principal
// point is not in the format: OpenNI2 sources assume the image centre. Returns false (and
// reports through GoogleTest) if the file cannot be written or the frames do not fit K.
bool write_oni(const std::filesystem::path& path, const Intrinsics& K, std::span<const std::vector<std::uint16_t>> frames,
               std::span<const std::uint64_t> timestamps_us);

// The depth frames of a millimetre recording (sidecar "depth_format": "mm") as an .oni
// (write_oni), time-stamped with the recording's own times in microseconds. Returns the number
// of frames written (0: failure, reported through GoogleTest).
int oni_from_recording(const std::filesystem::path& recording, const std::filesystem::path& oni);

}  // namespace fm::test
