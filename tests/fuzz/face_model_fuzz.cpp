// Generic face model files (storage/files/face_model_file.h parse_face_model). Each input is
// parsed as it is, then once more with its trailing FNV-1a hash made right, so that the fuzzer
// gets past the hash to the content checks. An accepted version-2 file is written back to the
// same bytes.
#include <cstring>
#include <string>

#include "storage/files/face_model_file.h"
#include "tests/fuzz/fuzz_target.h"

namespace fm::fuzz_face_model {
namespace {

void parse_one(std::string_view bytes) {
  const Result<pose::FaceModel> m = parse_face_model(bytes);
  if (!m) {
    FM_FUZZ_CHECK(fuzz::one_line(m.error().message));
    return;
  }
  FM_FUZZ_CHECK(m->points.size() >= 100 && m->normals.size() == m->points.size() && m->region.size() == m->points.size());
  FM_FUZZ_CHECK(m->num_modes >= 0 && m->modes.size() == static_cast<std::size_t>(m->num_modes) * m->points.size());
  std::uint32_t version = 0;
  std::memcpy(&version, bytes.data() + 8, 4);
  if (version == kFaceModelFileVersion) FM_FUZZ_CHECK(face_model_to_bytes(*m) == bytes);
}

}  // namespace
}  // namespace fm::fuzz_face_model

FM_FUZZ_TARGET(face_model) {
  const std::string_view bytes = fm::fuzz::as_text(data, size);
  fm::fuzz_face_model::parse_one(bytes);
  fm::fuzz_face_model::parse_one(fm::fuzz::with_fnv1a_tail(bytes));
  return 0;
}
