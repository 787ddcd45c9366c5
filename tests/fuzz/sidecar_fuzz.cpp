// A recording's sidecar (facemorph.json: drivers/depth/fakenect_recording.h
// parse_sidecar_json, what ReplaySource::open reads) and a calibration file of intrinsics
// (parse_intrinsics_json, read_intrinsics_file's parser), on the same text.
#include <cmath>

#include <nlohmann/json.hpp>

#include "drivers/depth/fakenect_recording.h"
#include "tests/fuzz/fuzz_target.h"

namespace fm::fuzz_sidecar {
namespace {

// `K` as read from `j` (the intrinsics object): in range, and the sides the file's own numbers
// (a JSON integer beyond int must not wrap into range).
void check_intrinsics(const Intrinsics& K, const nlohmann::json& j) {
  FM_FUZZ_CHECK(K.width > 0 && K.height > 0 && K.width <= 4096 && K.height <= 4096);
  FM_FUZZ_CHECK(j.is_object() && j["width"] == K.width && j["height"] == K.height);
  FM_FUZZ_CHECK(K.width % 4 == 0 && K.height % 4 == 0);
  FM_FUZZ_CHECK(K.fx > 0 && K.fy > 0 && std::isfinite(K.fx + K.fy + K.cx + K.cy));
}

}  // namespace
}  // namespace fm::fuzz_sidecar

FM_FUZZ_TARGET(sidecar) {
  using namespace fm;
  const std::string_view text = fuzz::as_text(data, size);
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  SensorInfo info;
  if (const Status s = parse_sidecar_json(text, info); s) {
    fuzz_sidecar::check_intrinsics(info.intrinsics, j["intrinsics"]);
    FM_FUZZ_CHECK(info.intrinsics_source == "sidecar");
  } else {
    FM_FUZZ_CHECK(fuzz::one_line(s.error().message));
  }
  if (const Result<Intrinsics> K = parse_intrinsics_json(text); K) {
    fuzz_sidecar::check_intrinsics(*K, j.contains("intrinsics") ? j["intrinsics"] : j);
  } else {
    FM_FUZZ_CHECK(fuzz::one_line(K.error().message));
  }
  return 0;
}
