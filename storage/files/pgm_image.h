// 8-bit binary PGM images (P5, maxval <= 255), e.g. the simulator's per-frame label images
// (groundtruth/labels/NNNN.pgm). Header: "P5", width, height, maxval separated by whitespace
// (comments '#' to end of line allowed), one whitespace byte, then width*height bytes.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string_view>
#include <vector>

#include "algo/core/result.h"

namespace fm {

struct Gray8Image {
  int width = 0, height = 0;
  std::vector<std::uint8_t> pixels;  // row-major
};

inline constexpr int kPgmMaxSide = 16384;

// Errors (one line starting "pgm: "): kParse (not P5, bad header, maxval > 255, size mismatch),
// kOutOfRange (a side beyond kPgmMaxSide), kIo (from reading). Thread-safe.
[[nodiscard]] Result<Gray8Image> parse_pgm8(std::string_view bytes);
[[nodiscard]] Result<Gray8Image> read_pgm8(const std::filesystem::path& path);

}  // namespace fm
