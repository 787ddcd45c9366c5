#include "storage/files/shape_model_file.h"

#include <bit>
#include <cstring>

#include "storage/files/atomic_write.h"

namespace fm {
namespace {

constexpr char kMagic[8] = {'F', 'M', 'S', 'S', 'M', '\r', '\n', '\x1a'};
constexpr std::size_t kHeaderBytes = 8 + 4 * 4;

std::uint64_t fnv1a(std::string_view bytes) {
  std::uint64_t h = 1469598103934665603ull;
  for (char c : bytes) {
    h ^= static_cast<std::uint8_t>(c);
    h *= 1099511628211ull;
  }
  return h;
}

void put_u32(std::string& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xffu));
}
void put_u64(std::string& out, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xffu));
}

class Reader {
 public:
  explicit Reader(std::string_view b) : b_(b) {}
  std::uint32_t u32() {
    std::uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v |= static_cast<std::uint32_t>(static_cast<std::uint8_t>(b_[pos_ + static_cast<std::size_t>(i)])) << (8 * i);
    pos_ += 4;
    return v;
  }
  std::uint64_t u64() {
    std::uint64_t v = 0;
    for (int i = 0; i < 8; ++i) v |= static_cast<std::uint64_t>(static_cast<std::uint8_t>(b_[pos_ + static_cast<std::size_t>(i)])) << (8 * i);
    pos_ += 8;
    return v;
  }
  double f64() { return std::bit_cast<double>(u64()); }
  float f32() { return std::bit_cast<float>(u32()); }
  std::size_t pos() const { return pos_; }

 private:
  std::string_view b_;
  std::size_t pos_ = 0;
};

Error parse_error(const std::string& what) { return make_error(ErrorCode::kParse, "shape model: " + what); }

}  // namespace

std::string shape_model_to_bytes(const ssm::ShapeModel& m) {
  std::string out(kMagic, sizeof kMagic);
  put_u32(out, kShapeModelFileVersion);
  put_u32(out, static_cast<std::uint32_t>(m.num_surface_points));
  put_u32(out, static_cast<std::uint32_t>(m.num_modes()));
  put_u32(out, static_cast<std::uint32_t>(m.training_count));
  for (VertexId v : m.template_vertex) put_u32(out, static_cast<std::uint32_t>(v));
  for (Eigen::Index i = 0; i < m.mean.size(); ++i) put_u64(out, std::bit_cast<std::uint64_t>(m.mean[i]));
  for (Eigen::Index k = 0; k < m.variances.size(); ++k) put_u64(out, std::bit_cast<std::uint64_t>(m.variances[k]));
  for (Eigen::Index k = 0; k < m.modes.cols(); ++k) {
    for (Eigen::Index i = 0; i < m.modes.rows(); ++i) put_u32(out, std::bit_cast<std::uint32_t>(static_cast<float>(m.modes(i, k))));
  }
  put_u64(out, fnv1a(out));
  return out;
}

Result<ssm::ShapeModel> parse_shape_model(std::string_view bytes) {
  if (bytes.size() < kHeaderBytes || std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0) {
    return parse_error("not a facemorph shape model file (bad magic)");
  }
  Reader r(bytes.substr(sizeof kMagic));
  const std::uint32_t version = r.u32();
  if (version != kShapeModelFileVersion) {
    return make_error(ErrorCode::kUnsupported, "shape model: file version " + std::to_string(version) +
                                                   ", this build reads version " + std::to_string(kShapeModelFileVersion));
  }
  const std::uint32_t P = r.u32(), K = r.u32(), n_train = r.u32();
  if (P > kShapeModelMaxPoints || K > kShapeModelMaxModes) {
    return make_error(ErrorCode::kOutOfRange, "shape model: " + std::to_string(P) + " points and " + std::to_string(K) +
                                                  " modes exceed the limits (" + std::to_string(kShapeModelMaxPoints) +
                                                  ", " + std::to_string(kShapeModelMaxModes) + ")");
  }
  const std::uint64_t rows = 3ull * (P + 4ull);
  const std::uint64_t expected = kHeaderBytes + 4ull * P + 8ull * rows + 8ull * K + 4ull * rows * K + 8ull;
  if (bytes.size() != expected) {
    return parse_error("file has " + std::to_string(bytes.size()) + " bytes, its header implies " + std::to_string(expected) +
                       (bytes.size() < expected ? " (truncated)" : " (trailing bytes)"));
  }
  Reader h(bytes.substr(bytes.size() - 8));
  if (h.u64() != fnv1a(bytes.substr(0, bytes.size() - 8))) return parse_error("hash mismatch (the file is damaged)");
  ssm::ShapeModel m;
  m.num_surface_points = static_cast<std::int32_t>(P);
  m.training_count = static_cast<std::int32_t>(n_train);
  m.template_vertex.resize(P);
  for (auto& v : m.template_vertex) v = static_cast<VertexId>(r.u32());
  const auto R = static_cast<Eigen::Index>(rows), Kx = static_cast<Eigen::Index>(K);
  m.mean.resize(R);
  for (Eigen::Index i = 0; i < R; ++i) m.mean[i] = r.f64();
  m.variances.resize(Kx);
  for (Eigen::Index k = 0; k < Kx; ++k) m.variances[k] = r.f64();
  m.modes.resize(R, Kx);
  for (Eigen::Index k = 0; k < Kx; ++k) {
    for (Eigen::Index i = 0; i < R; ++i) m.modes(i, k) = static_cast<double>(r.f32());
  }
  if (auto s = ssm::validate_shape_model(m); !s) return parse_error(s.error().message);
  return m;
}

Result<ssm::ShapeModel> read_shape_model(const std::filesystem::path& path) {
  auto bytes = read_file_limited(path, kShapeModelMaxFileBytes);
  if (!bytes) return std::move(bytes).error();
  auto m = parse_shape_model(*bytes);
  if (!m) return make_error(m.error().code, m.error().message + " (" + path.string() + ")");
  return m;
}

Status write_shape_model(const std::filesystem::path& path, const ssm::ShapeModel& m) {
  if (auto s = ssm::validate_shape_model(m); !s) return s;
  return write_file_atomic(path, shape_model_to_bytes(m));
}

}  // namespace fm
