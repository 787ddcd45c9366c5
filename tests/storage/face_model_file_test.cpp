#include "storage/files/face_model_file.h"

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
    m.region.push_back(i % 3 == 0 ? pose::FaceRegion::kNeck : pose::FaceRegion::kFace);
  }
  return m;
}

TEST(FaceModelFile, RoundTripsBitForBit) {
  const std::string bytes = face_model_to_bytes(small_model());
  auto m = parse_face_model(bytes);
  ASSERT_TRUE(m.ok()) << m.error().message;
  EXPECT_EQ(m->points.size(), 120u);
  EXPECT_EQ(m->points[7], small_model().points[7]);
  EXPECT_EQ(m->region[3], pose::FaceRegion::kNeck);
  EXPECT_EQ(face_model_to_bytes(*m), bytes);
}

TEST(FaceModelFile, RefusesDamagedFiles) {
  const std::string good = face_model_to_bytes(small_model());
  std::string flipped = good;
  flipped[100] = static_cast<char>(flipped[100] ^ 1);
  std::string version = good;
  version[8] = 2;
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
               {huge, ErrorCode::kOutOfRange}};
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
}

}  // namespace
}  // namespace fm
