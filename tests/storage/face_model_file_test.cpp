#include "storage/files/face_model_file.h"

#include <algorithm>
#include <cstdint>
#include <string>

#include <gtest/gtest.h>

namespace fm {
namespace {

pose::FaceModel small_model() {
  pose::FaceModel m;
  m.spacing_m = 0.004f;
  for (int i = 0; i < 120; ++i) {
    m.points.emplace_back(0.001f * static_cast<float>(i), -0.002f * static_cast<float>(i), 0.1f);
    m.normals.emplace_back(0.0f, 0.0f, 1.0f);
    m.region.push_back(i >= 110 ? pose::FaceRegion::kScalp : i % 3 == 0 ? pose::FaceRegion::kNeck : pose::FaceRegion::kFace);
  }
  m.num_modes = 2;
  for (int k = 0; k < 2; ++k) {
    for (int i = 0; i < 120; ++i) m.modes.emplace_back(0.0f, 0.001f * static_cast<float>(k + 1), 0.0001f * static_cast<float>(i));
  }
  return m;
}

// The same model as version 1 wrote it (no modes): header without K, no mode block.
std::string as_version_1(const std::string& v2, std::size_t points) {
  std::string b = v2.substr(0, 8) + std::string("\x01\0\0\0", 4) + v2.substr(12, 8) + v2.substr(24, points * 25);
  std::uint64_t h = 1469598103934665603ull;
  for (const char c : b) {
    h ^= static_cast<unsigned char>(c);
    h *= 1099511628211ull;
  }
  b.append(reinterpret_cast<const char*>(&h), 8);
  return b;
}

TEST(FaceModelFile, RoundTripsBitForBit) {
  const std::string bytes = face_model_to_bytes(small_model());
  auto m = parse_face_model(bytes);
  ASSERT_TRUE(m.ok()) << m.error().message;
  EXPECT_EQ(m->points.size(), 120u);
  EXPECT_EQ(m->points[7], small_model().points[7]);
  EXPECT_EQ(m->region[3], pose::FaceRegion::kNeck);
  EXPECT_EQ(m->region[115], pose::FaceRegion::kScalp);
  ASSERT_EQ(m->num_modes, 2);
  EXPECT_EQ(m->mode(1, 7), small_model().mode(1, 7));
  EXPECT_EQ(face_model_to_bytes(*m), bytes);
}

TEST(FaceModelFile, ReadsVersion1AsARigidModel) {
  auto m = parse_face_model(as_version_1(face_model_to_bytes(small_model()), 120));
  ASSERT_TRUE(m.ok()) << m.error().message;
  EXPECT_EQ(m->points.size(), 120u);
  EXPECT_EQ(m->points[7], small_model().points[7]);
  EXPECT_EQ(m->num_modes, 0);
  EXPECT_TRUE(m->modes.empty());
}

TEST(FaceModelFile, RefusesDamagedFiles) {
  const std::string good = face_model_to_bytes(small_model());
  std::string flipped = good;
  flipped[100] = static_cast<char>(flipped[100] ^ 1);
  std::string version = good;
  version[8] = 3;
  std::string many_modes = good;
  many_modes[20] = 13;
  pose::FaceModel bad_mode = small_model();
  bad_mode.modes[5].x() = 1.0f;  // 1 m per standard deviation: not a face
  pose::FaceModel bad_region = small_model();
  bad_region.region[7] = static_cast<pose::FaceRegion>(4);  // hashed as written: only the value is wrong
  std::string huge = good;
  huge[12] = huge[13] = huge[14] = static_cast<char>(0x7f);
  const struct {
    std::string bytes;
    ErrorCode code;
  } cases[] = {{"", ErrorCode::kParse},
               {"FMSSM\r\n\x1a" + good.substr(8), ErrorCode::kParse},
               {good.substr(0, good.size() - 1), ErrorCode::kParse},
               {good + "x", ErrorCode::kParse},
               {flipped, ErrorCode::kParse},
               {version, ErrorCode::kUnsupported},
               {huge, ErrorCode::kOutOfRange},
               {many_modes, ErrorCode::kOutOfRange},
               {face_model_to_bytes(bad_mode), ErrorCode::kParse},
               {face_model_to_bytes(bad_region), ErrorCode::kParse}};
  for (const auto& c : cases) {
    auto m = parse_face_model(c.bytes);
    ASSERT_FALSE(m.ok());
    EXPECT_EQ(m.error().code, c.code) << m.error().message;
    EXPECT_EQ(m.error().message.rfind("face model: ", 0), 0u);
  }
}

TEST(FaceModelFile, TheCommittedModelLoads) {
  auto m = read_face_model(FM_FACE_MODEL_FILE);
  ASSERT_TRUE(m.ok()) << m.error().message;
  EXPECT_GT(m->points.size(), 3000u);
  EXPECT_GE(m->num_modes, 1);
  EXPECT_GT(std::count(m->region.begin(), m->region.end(), pose::FaceRegion::kScalp), 100);  // the scalp's strip
}

}  // namespace
}  // namespace fm
