#include "storage/files/landmarks_json.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>
#include <system_error>
#include <vector>

namespace fm {
namespace {

namespace fs = std::filesystem;

FaceLandmarks awkward_landmarks() {
  FaceLandmarks lm;
  lm.left_eye = Vec3(0.1, 1.0 / 3.0, -0.0);
  lm.right_eye = Vec3(-0.031234567890123456, 4.9406564584124654e-324, 2.2250738585072014e-308);
  lm.nose_tip = Vec3(1e300, -1e-300, 0.30000000000000004);
  lm.chin = Vec3(0, -0.12, 0.0625);
  return lm;
}

bool same_bits(const Vec3& a, const Vec3& b) { return std::memcmp(a.data(), b.data(), 3 * sizeof(double)) == 0; }

bool same_bits(const FaceLandmarks& a, const FaceLandmarks& b) {
  return same_bits(a.left_eye, b.left_eye) && same_bits(a.right_eye, b.right_eye) &&
         same_bits(a.nose_tip, b.nose_tip) && same_bits(a.chin, b.chin);
}

constexpr std::string_view kGood =
    R"({"left_eye":[0.03,0.02,0.1], "right_eye":[-0.03,0.02,0.1], "nose_tip":[0,0,0.13], "chin":[0,-0.09,0.09]})";

// kGood with the value of `key` replaced by `value` (text).
std::string with_value(const std::string& key, const std::string& value) {
  std::string text(kGood);
  const std::size_t at = text.find("\"" + key + "\":") + key.size() + 3;
  const std::size_t end = text.find(']', at) + 1;
  return text.replace(at, end - at, value);
}

TEST(LandmarksJson, RoundTripIsBitExact) {
  const FaceLandmarks lm = awkward_landmarks();
  Result<FaceLandmarks> back = parse_landmarks_json(landmarks_to_json(lm));
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_TRUE(same_bits(lm, *back));
  EXPECT_TRUE(std::signbit(back->left_eye.z()));
}

TEST(LandmarksJson, OutputIsDeterministicAndOrdered) {
  FaceLandmarks lm;
  lm.left_eye = Vec3(0.5, 0.25, -1);
  lm.right_eye = Vec3(0.1, 0, 0);
  lm.chin = Vec3(0, -0.125, 2);
  EXPECT_EQ(landmarks_to_json(lm),
            "{\n"
            "  \"left_eye\": [0.5, 0.25, -1],\n"
            "  \"right_eye\": [0.10000000000000001, 0, 0],\n"
            "  \"nose_tip\": [0, 0, 0],\n"
            "  \"chin\": [0, -0.125, 2]\n"
            "}\n");
  EXPECT_EQ(landmarks_to_json(awkward_landmarks()), landmarks_to_json(awkward_landmarks()));
}

TEST(LandmarksJson, ParsesIntegersAndIgnoresExtraKeys) {
  const std::string text =
      R"({"version": 2, "subject": {"id": "x", "list": [1, [2]]}, "left_eye": [1, 2, 3],)"
      R"( "right_eye": [-1, -2, -3], "nose_tip": [0.5, 0, 1e-3], "chin": [0, -0.09, 0.09], "notes": null})";
  Result<FaceLandmarks> lm = parse_landmarks_json(text);
  ASSERT_TRUE(lm.ok()) << lm.error().message;
  EXPECT_EQ(lm->left_eye, Vec3(1, 2, 3));
  EXPECT_EQ(lm->right_eye, Vec3(-1, -2, -3));
  EXPECT_EQ(lm->nose_tip, Vec3(0.5, 0, 1e-3));
  EXPECT_EQ(lm->chin, Vec3(0, -0.09, 0.09));
}

struct BadJsonCase {
  std::string name;
  std::string text;
  std::string word;
};

TEST(LandmarksJson, MalformedInputNamesTheProblem) {
  std::string missing_chin(kGood);
  missing_chin.replace(missing_chin.find("\"chin\""), 6, "\"jaw\"");
  const std::vector<BadJsonCase> cases = {
      {"invalid json", "{\"left_eye\": [1, 2, 3]", "invalid JSON"},
      {"empty", "", "invalid JSON"},
      {"trailing comma", with_value("chin", "[0, 0, 0,]"), "invalid JSON"},
      {"top level array", "[1, 2, 3]", "not a JSON object"},
      {"top level number", "42", "not a JSON object"},
      {"missing key", missing_chin, "missing key 'chin'"},
      {"missing first", R"({"right_eye":[0,0,0], "nose_tip":[0,0,0], "chin":[0,0,0]})", "missing key 'left_eye'"},
      {"not an array", with_value("nose_tip", "5"), "'nose_tip' is not an array"},
      {"object", with_value("left_eye", "{\"x\": 1}"), "'left_eye' is not an array"},
      {"too short", with_value("right_eye", "[1, 2]"), "'right_eye' has 2 elements"},
      {"too long", with_value("chin", "[1, 2, 3, 4]"), "'chin' has 4 elements"},
      {"string", with_value("chin", "[1, \"2\", 3]"), "'chin'[1] is not a number"},
      {"null", with_value("left_eye", "[null, 2, 3]"), "'left_eye'[0] is not a number"},
      {"bool", with_value("nose_tip", "[1, 2, true]"), "'nose_tip'[2] is not a number"},
      {"nested", with_value("chin", "[[1], 2, 3]"), "'chin'[0] is not a number"},
      {"overflow", with_value("chin", "[1, 2, 1e999]"), "'chin': number is not finite"},
      {"negative overflow", with_value("left_eye", "[-1e400, 2, 3]"), "'left_eye': number is not finite"},
      {"overflow in extra key", R"({"odd\nkey": 1e999})", "'odd?key': number is not finite"},
  };
  for (const BadJsonCase& c : cases) {
    SCOPED_TRACE(c.name);
    Result<FaceLandmarks> lm = parse_landmarks_json(c.text);
    ASSERT_FALSE(lm.ok());
    EXPECT_EQ(lm.error().code, ErrorCode::kParse);
    EXPECT_NE(lm.error().message.find(c.word), std::string::npos) << lm.error().message;
    EXPECT_EQ(lm.error().message.rfind("landmarks: ", 0), 0U) << lm.error().message;
    EXPECT_EQ(lm.error().message.find('\n'), std::string::npos) << lm.error().message;
  }
}

TEST(LandmarksJson, NonFiniteIsWrittenAsNullAndRejected) {
  FaceLandmarks lm = awkward_landmarks();
  lm.nose_tip.y() = std::numeric_limits<double>::infinity();
  const std::string text = landmarks_to_json(lm);
  EXPECT_NE(text.find("null"), std::string::npos);
  Result<FaceLandmarks> back = parse_landmarks_json(text);
  ASSERT_FALSE(back.ok());
  EXPECT_NE(back.error().message.find("'nose_tip'[1]"), std::string::npos) << back.error().message;
}

class LandmarksFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    dir_ = fs::temp_directory_path() / ("fm_landmarks_test_" + std::to_string(::getpid()) + "_" + name);
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  std::vector<std::string> entries() const {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir_)) names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
  }
  static std::string slurp(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  }
  fs::path dir_;
};

TEST_F(LandmarksFileTest, WriteThenRead) {
  const fs::path p = dir_ / "landmarks.json";
  Status st = write_landmarks_json(p, awkward_landmarks());
  ASSERT_TRUE(st.ok()) << st.error().message;
  EXPECT_EQ(slurp(p), landmarks_to_json(awkward_landmarks()));
  Result<FaceLandmarks> back = read_landmarks_json(p);
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_TRUE(same_bits(awkward_landmarks(), *back));
  EXPECT_EQ(entries(), std::vector<std::string>{"landmarks.json"});
}

TEST_F(LandmarksFileTest, WriteIntoMissingDirectoryFails) {
  const fs::path p = dir_ / "missing" / "landmarks.json";
  Status st = write_landmarks_json(p, awkward_landmarks());
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.error().code, ErrorCode::kIo);
  EXPECT_NE(st.error().message.find("No such file or directory"), std::string::npos) << st.error().message;
  EXPECT_FALSE(fs::exists(p));
  EXPECT_EQ(entries(), std::vector<std::string>{});
}

TEST_F(LandmarksFileTest, FailedWriteLeavesExistingTargetUntouched) {
  const fs::path p = dir_ / "landmarks.json";
  ASSERT_TRUE(write_landmarks_json(p, awkward_landmarks()).ok());
  const std::string before = slurp(p);
  FaceLandmarks bad = awkward_landmarks();
  bad.chin.x() = std::numeric_limits<double>::quiet_NaN();
  Status st = write_landmarks_json(p, bad);
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(st.error().message.find("chin"), std::string::npos) << st.error().message;
  EXPECT_EQ(slurp(p), before);

  const fs::path dir_target = dir_ / "taken";  // rename() cannot replace a directory
  fs::create_directory(dir_target);
  Status st2 = write_landmarks_json(dir_target, awkward_landmarks());
  ASSERT_FALSE(st2.ok());
  EXPECT_EQ(st2.error().code, ErrorCode::kIo);
  EXPECT_TRUE(fs::is_directory(dir_target));
  EXPECT_EQ(entries(), (std::vector<std::string>{"landmarks.json", "taken"}));
}

TEST_F(LandmarksFileTest, ReadErrors) {
  Result<FaceLandmarks> missing = read_landmarks_json(dir_ / "absent.json");
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.error().code, ErrorCode::kIo);
  EXPECT_NE(missing.error().message.find("No such file"), std::string::npos) << missing.error().message;

  const fs::path bad = dir_ / "bad.json";
  std::ofstream(bad) << with_value("chin", "[1, 2]");
  Result<FaceLandmarks> parsed = read_landmarks_json(bad);
  ASSERT_FALSE(parsed.ok());
  EXPECT_EQ(parsed.error().code, ErrorCode::kParse);
  EXPECT_NE(parsed.error().message.find("bad.json': 'chin' has 2 elements"), std::string::npos)
      << parsed.error().message;

  const fs::path huge = dir_ / "huge.json";
  std::ofstream(huge) << "{}";
  fs::resize_file(huge, kLandmarksMaxFileBytes + 1);
  Result<FaceLandmarks> too_big = read_landmarks_json(huge);
  ASSERT_FALSE(too_big.ok());
  EXPECT_EQ(too_big.error().code, ErrorCode::kOutOfRange);
}

}  // namespace
}  // namespace fm
