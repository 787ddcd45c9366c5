// PNG output for previews (a depth frame, a shaded head): 8-bit grey or RGB, via libpng,
// written atomically.
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>

#include "algo/core/result.h"

namespace fm {

// channels: 1 (grey) or 3 (RGB); pixels row-major, width*height*channels bytes.
Result<std::string> encode_png(std::span<const std::uint8_t> pixels, int width, int height, int channels);
[[nodiscard]] Status write_png(const std::filesystem::path& path, std::span<const std::uint8_t> pixels, int width,
                               int height, int channels);

}  // namespace fm
