#include "storage/files/pgm_image.h"

#include <cctype>
#include <string>

#include "storage/files/atomic_write.h"

namespace fm {
namespace {

// Next header integer at pos (skips whitespace and comments); -1 if none.
long next_int(std::string_view b, std::size_t& pos) {
  while (pos < b.size()) {
    if (b[pos] == '#') {
      while (pos < b.size() && b[pos] != '\n') ++pos;
    } else if (std::isspace(static_cast<unsigned char>(b[pos])) != 0) {
      ++pos;
    } else {
      break;
    }
  }
  long v = 0;
  int digits = 0;
  while (pos < b.size() && std::isdigit(static_cast<unsigned char>(b[pos])) != 0 && digits < 9) {
    v = v * 10 + (b[pos] - '0');
    ++pos;
    ++digits;
  }
  return digits == 0 ? -1 : v;
}

}  // namespace

Result<Gray8Image> parse_pgm8(std::string_view b) {
  if (b.size() < 2 || b[0] != 'P' || b[1] != '5') return make_error(ErrorCode::kParse, "pgm: not a binary PGM (P5)");
  std::size_t pos = 2;
  const long w = next_int(b, pos), h = next_int(b, pos), maxval = next_int(b, pos);
  if (w <= 0 || h <= 0 || maxval <= 0) return make_error(ErrorCode::kParse, "pgm: malformed header");
  if (w > kPgmMaxSide || h > kPgmMaxSide) return make_error(ErrorCode::kOutOfRange, "pgm: image larger than 16384 pixels a side");
  if (maxval > 255) return make_error(ErrorCode::kParse, "pgm: not 8-bit (maxval " + std::to_string(maxval) + ")");
  if (pos >= b.size() || std::isspace(static_cast<unsigned char>(b[pos])) == 0) return make_error(ErrorCode::kParse, "pgm: malformed header");
  ++pos;
  const auto n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  if (b.size() - pos != n) {
    return make_error(ErrorCode::kParse, "pgm: " + std::to_string(b.size() - pos) + " pixel bytes for " + std::to_string(w) + "x" + std::to_string(h));
  }
  Gray8Image img;
  img.width = static_cast<int>(w);
  img.height = static_cast<int>(h);
  img.pixels.assign(reinterpret_cast<const std::uint8_t*>(b.data() + pos), reinterpret_cast<const std::uint8_t*>(b.data() + b.size()));
  return img;
}

Result<Gray8Image> read_pgm8(const std::filesystem::path& path) {
  auto bytes = read_file_limited(path, std::uintmax_t{1} << 28);
  if (!bytes) return std::move(bytes).error();
  auto img = parse_pgm8(*bytes);
  if (!img) return make_error(img.error().code, path.string() + ": " + img.error().message);
  return img;
}

}  // namespace fm
