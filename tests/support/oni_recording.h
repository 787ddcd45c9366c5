// .oni recordings for tests, written by OpenNI2's own Recorder from its DummyDevice's depth
// stream (320x240 millimetres, URI "Dummy"), and the one patch that makes OniFile 2.2 play them
// (see inspect_oni). Used by the OpenNI2 source's suite and the daemon's end-to-end suite.
// Reports failures through GoogleTest (EXPECT_*): test code only.
#pragma once

#include <cstdint>
#include <filesystem>
#include <vector>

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

}  // namespace fm::test
