// Face shape model files (storage/files/shape_model_file.h parse_shape_model), as they are and
// with their hash made right (fuzz::with_fnv1a_tail). An accepted model passes
// validate_shape_model() and is written back to the same bytes.
#include <string>

#include "storage/files/shape_model_file.h"
#include "tests/fuzz/fuzz_target.h"

namespace fm::fuzz_shape_model {
namespace {

void parse_one(std::string_view bytes) {
  const Result<ssm::ShapeModel> m = parse_shape_model(bytes);
  if (!m) {
    FM_FUZZ_CHECK(fuzz::one_line(m.error().message));
    return;
  }
  FM_FUZZ_CHECK(ssm::validate_shape_model(*m).ok());
  FM_FUZZ_CHECK(shape_model_to_bytes(*m) == bytes);
}

}  // namespace
}  // namespace fm::fuzz_shape_model

FM_FUZZ_TARGET(shape_model) {
  const std::string_view bytes = fm::fuzz::as_text(data, size);
  fm::fuzz_shape_model::parse_one(bytes);
  fm::fuzz_shape_model::parse_one(fm::fuzz::with_fnv1a_tail(bytes));
  return 0;
}
