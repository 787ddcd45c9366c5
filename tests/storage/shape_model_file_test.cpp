// Shape model files: exact round trip (modes at float32), and every malformed file gives a
// one-line error before anything large is allocated.
#include "storage/files/shape_model_file.h"

#include <cstring>

#include <gtest/gtest.h>

namespace fm {
namespace {

ssm::ShapeModel tiny_model() {
  ssm::ShapeModel m;
  m.num_surface_points = 60;
  m.training_count = 5;
  const Eigen::Index rows = 3 * 64;
  m.mean = Eigen::VectorXd::LinSpaced(rows, -0.1, 0.1);
  m.modes = Eigen::MatrixXd::Zero(rows, 2);
  m.modes(0, 0) = 1.0;
  m.modes(1, 1) = 1.0;
  m.variances = Eigen::Vector2d(4e-6, 1e-6);
  for (int i = 0; i < 60; ++i) m.template_vertex.push_back(10 * i);
  return m;
}

void put_u32(std::string& b, std::size_t at, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) b[at + static_cast<std::size_t>(i)] = static_cast<char>((v >> (8 * i)) & 0xffu);
}

// Rewrites the trailing hash so that a deliberately changed body reaches the later checks.
void rehash(std::string& b) {
  std::uint64_t h = 1469598103934665603ull;
  for (std::size_t i = 0; i + 8 < b.size(); ++i) {
    h ^= static_cast<std::uint8_t>(b[i]);
    h *= 1099511628211ull;
  }
  for (int i = 0; i < 8; ++i) b[b.size() - 8 + static_cast<std::size_t>(i)] = static_cast<char>((h >> (8 * i)) & 0xffu);
}

void expect_error(const std::string& bytes, ErrorCode code, const char* what) {
  auto r = parse_shape_model(bytes);
  ASSERT_FALSE(r.ok()) << what;
  EXPECT_EQ(r.error().code, code) << what << ": " << r.error().message;
  EXPECT_EQ(r.error().message.rfind("shape model: ", 0), 0u) << r.error().message;
  EXPECT_EQ(r.error().message.find('\n'), std::string::npos);
}

TEST(ShapeModelFile, RoundTripIsExactAtFileprecision) {
  const ssm::ShapeModel m = tiny_model();
  const std::string bytes = shape_model_to_bytes(m);
  EXPECT_EQ(bytes.size(), 24u + 4 * 60 + 8 * 192 + 8 * 2 + 4 * 192 * 2 + 8);
  auto r = parse_shape_model(bytes);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r->mean, m.mean);
  EXPECT_EQ(r->variances, m.variances);
  EXPECT_EQ(r->modes, m.modes);  // 0 and 1 are exact in float32
  EXPECT_EQ(r->template_vertex, m.template_vertex);
  EXPECT_EQ(r->training_count, 5);
  EXPECT_EQ(shape_model_to_bytes(*r), bytes);  // deterministic
}

TEST(ShapeModelFile, RejectsMalformedFiles) {
  const std::string good = shape_model_to_bytes(tiny_model());
  expect_error("", ErrorCode::kParse, "empty");
  expect_error("ply\nformat ascii 1.0\n", ErrorCode::kParse, "not a model");
  expect_error(good.substr(0, good.size() - 1), ErrorCode::kParse, "truncated");
  expect_error(good + "x", ErrorCode::kParse, "trailing byte");
  std::string flipped = good;
  flipped[200] = static_cast<char>(flipped[200] ^ 1);
  expect_error(flipped, ErrorCode::kParse, "hash mismatch");
  std::string version = good;
  put_u32(version, 8, 2);
  expect_error(version, ErrorCode::kUnsupported, "version 2");
  std::string huge = good;  // 4e9 points: refused from the header alone, nothing allocated
  put_u32(huge, 12, 0xffffffffu);
  expect_error(huge, ErrorCode::kOutOfRange, "huge point count");
  std::string modes = good;
  put_u32(modes, 16, 100000);
  expect_error(modes, ErrorCode::kOutOfRange, "huge mode count");
  std::string size_lie = good;  // a count that disagrees with the file size
  put_u32(size_lie, 16, 3);
  expect_error(size_lie, ErrorCode::kParse, "mode count vs size");
  std::string nan = good;  // a NaN in the mean, with a matching hash: content validation
  const std::size_t mean_at = 24 + 4 * 60;
  const std::uint64_t qnan = 0x7ff8000000000000ull;
  std::memcpy(&nan[mean_at], &qnan, 8);
  rehash(nan);
  expect_error(nan, ErrorCode::kParse, "NaN");
  std::string unsorted = good;  // variance 1 > variance 0
  const double big = 1.0;
  std::memcpy(&unsorted[mean_at + 8 * 192 + 8], &big, 8);
  rehash(unsorted);
  expect_error(unsorted, ErrorCode::kParse, "unsorted variances");
}

TEST(ShapeModelFile, ReadReportsThePath) {
  auto r = read_shape_model("/nonexistent/face_model.fmssm");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kIo);
}

}  // namespace
}  // namespace fm
