#include "storage/files/face_model_file.h"

#include <cmath>
#include <cstring>

#include "algo/core/assert.h"
#include "storage/files/atomic_write.h"

namespace fm {
namespace {

constexpr std::string_view kMagic{"FMHM\r\n\x1a\n", 8};
constexpr std::size_t kHeaderBytesV1 = 8 + 4 + 4 + 4;
constexpr std::size_t kHeaderBytes = kHeaderBytesV1 + 4;

std::uint64_t fnv1a(std::string_view bytes) {
  std::uint64_t h = 1469598103934665603ull;
  for (const char c : bytes) {
    h ^= static_cast<unsigned char>(c);
    h *= 1099511628211ull;
  }
  return h;
}

template <typename T>
void put(std::string& out, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));  // the targets are little-endian (x86-64, aarch64)
  out.append(b, sizeof(T));
}

template <typename T>
T get(std::string_view b, std::size_t& pos) {
  T v;
  std::memcpy(&v, b.data() + pos, sizeof(T));
  pos += sizeof(T);
  return v;
}

Error parse_error(const std::string& what) { return make_error(ErrorCode::kParse, "face model: " + what); }

}  // namespace

std::string face_model_to_bytes(const pose::FaceModel& m) {
  FM_ASSERT(m.normals.size() == m.points.size() && m.region.size() == m.points.size(), "face model: sizes differ");
  FM_ASSERT(m.num_modes >= 0 && m.num_modes <= pose::kMaxShapeModes &&
                m.modes.size() == static_cast<std::size_t>(m.num_modes) * m.points.size(),
            "face model: modes do not match");
  std::string out(kMagic);
  put<std::uint32_t>(out, kFaceModelFileVersion);
  put<std::uint32_t>(out, static_cast<std::uint32_t>(m.points.size()));
  put<float>(out, m.spacing_m);
  put<std::uint32_t>(out, static_cast<std::uint32_t>(m.num_modes));
  for (std::size_t i = 0; i < m.points.size(); ++i) {
    for (int k = 0; k < 3; ++k) put<float>(out, m.points[i][k]);
    for (int k = 0; k < 3; ++k) put<float>(out, m.normals[i][k]);
  }
  for (const pose::FaceRegion r : m.region) put<std::uint8_t>(out, static_cast<std::uint8_t>(r));
  for (const pose::Vec3f& d : m.modes) {
    for (int k = 0; k < 3; ++k) put<float>(out, d[k]);
  }
  put<std::uint64_t>(out, fnv1a(out));
  return out;
}

Result<pose::FaceModel> parse_face_model(std::string_view b) {
  if (b.size() < kHeaderBytesV1 || b.substr(0, 8) != kMagic) return parse_error("not a face model file (bad magic)");
  std::size_t pos = 8;
  const auto version = get<std::uint32_t>(b, pos);
  if (version != 1 && version != kFaceModelFileVersion) {
    return make_error(ErrorCode::kUnsupported, "face model: version " + std::to_string(version) + " (this build reads 1 and 2)");
  }
  const auto n = get<std::uint32_t>(b, pos);
  const auto spacing = get<float>(b, pos);
  if (version >= 2 && b.size() < kHeaderBytes) return parse_error("truncated header");
  const std::uint32_t modes = version >= 2 ? get<std::uint32_t>(b, pos) : 0u;
  if (n > kFaceModelMaxPoints) return make_error(ErrorCode::kOutOfRange, "face model: " + std::to_string(n) + " points (limit 1000000)");
  if (modes > static_cast<std::uint32_t>(pose::kMaxShapeModes)) {
    return make_error(ErrorCode::kOutOfRange, "face model: " + std::to_string(modes) + " shape modes (limit " +
                                                  std::to_string(pose::kMaxShapeModes) + ")");
  }
  const std::size_t want = (version >= 2 ? kHeaderBytes : kHeaderBytesV1) + static_cast<std::size_t>(n) * 25 +
                           static_cast<std::size_t>(modes) * n * 12 + 8;
  if (b.size() != want) {
    return parse_error(std::to_string(b.size()) + " bytes, the header implies " + std::to_string(want) +
                       (b.size() < want ? " (truncated)" : " (trailing bytes)"));
  }
  std::size_t hp = want - 8;
  if (get<std::uint64_t>(b, hp) != fnv1a(b.substr(0, want - 8))) return parse_error("hash mismatch (the file is damaged)");
  if (!(spacing > 0.0f && spacing < 0.1f)) return parse_error("spacing out of range");
  if (n < 100) return parse_error("fewer than 100 points");
  pose::FaceModel m;
  m.spacing_m = spacing;
  m.points.resize(n);
  m.normals.resize(n);
  m.region.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) m.points[i][k] = get<float>(b, pos);
    for (int k = 0; k < 3; ++k) m.normals[i][k] = get<float>(b, pos);
    if (!m.points[i].allFinite() || !m.normals[i].allFinite() || std::fabs(m.normals[i].norm() - 1.0f) > 1e-3f) {
      return parse_error("point " + std::to_string(i) + " is not finite with a unit normal");
    }
  }
  for (std::size_t i = 0; i < n; ++i) {
    const auto r = get<std::uint8_t>(b, pos);
    if (r < 1 || r > 3) return parse_error("point " + std::to_string(i) + " has region " + std::to_string(r) + " (want 1, 2 or 3)");
    m.region[i] = static_cast<pose::FaceRegion>(r);
  }
  m.num_modes = static_cast<int>(modes);
  m.modes.resize(static_cast<std::size_t>(modes) * n);
  for (std::size_t i = 0; i < m.modes.size(); ++i) {
    for (int k = 0; k < 3; ++k) m.modes[i][k] = get<float>(b, pos);
    if (!m.modes[i].allFinite() || m.modes[i].norm() > 0.1f) {
      return parse_error("shape mode " + std::to_string(i / n) + " is not finite or exceeds 0.1 m at point " + std::to_string(i % n));
    }
  }
  return m;
}

Result<pose::FaceModel> read_face_model(const std::filesystem::path& path) {
  auto bytes = read_file_limited(path, kHeaderBytes + std::uintmax_t{kFaceModelMaxPoints} * (25 + 12 * pose::kMaxShapeModes) + 8);
  if (!bytes) return std::move(bytes).error();
  auto m = parse_face_model(*bytes);
  if (!m) return make_error(m.error().code, path.string() + ": " + m.error().message);
  return m;
}

Status write_face_model(const std::filesystem::path& path, const pose::FaceModel& m) {
  return write_file_atomic(path, face_model_to_bytes(m));
}

}  // namespace fm
