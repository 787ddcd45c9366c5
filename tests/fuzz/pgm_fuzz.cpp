// 8-bit PGM images (storage/files/pgm_image.h parse_pgm8: the simulator's label images).
#include "storage/files/pgm_image.h"
#include "tests/fuzz/fuzz_target.h"

FM_FUZZ_TARGET(pgm) {
  using namespace fm;
  const Result<Gray8Image> img = parse_pgm8(fuzz::as_text(data, size));
  if (!img) {
    FM_FUZZ_CHECK(fuzz::one_line(img.error().message));
    return 0;
  }
  FM_FUZZ_CHECK(img->width > 0 && img->height > 0 && img->width <= kPgmMaxSide && img->height <= kPgmMaxSide);
  FM_FUZZ_CHECK(img->pixels.size() == static_cast<std::size_t>(img->width) * static_cast<std::size_t>(img->height));
  FM_FUZZ_CHECK(img->pixels.size() < size);
  return 0;
}
