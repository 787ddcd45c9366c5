#include "algo/calib/board_calibration.h"

#include <cmath>
#include <numbers>
#include <vector>

#include <gtest/gtest.h>

#include "sim/calibration_board.h"
#include "sim/random.h"

namespace fm::calib {
namespace {

// The tolerance on a recovered focal scale. A hole of radius r pixels has about 2 pi r rim
// pixels; if each fell on either side at random (the worst case, p = 1/2) its centroid would
// move by sqrt(2 pi r / 4 * r^2 / 2) / (pi r^2) = 0.2 / sqrt(r) pixels per axis: 0.05 px for
// the 50 mm holes at 0.8 m (r = 18 px), 0.06 px at 1.1 m. The board's longest pairs span 4
// spacings (290 px at 0.8 m, 210 px at 1.1 m), so one pair's length errs by at most about
// 0.06 sqrt(2) / 210 = 4e-4, and the least squares over 190 pairs by less. 1e-3 is twice that
// single-pair bound, and a tenth of the 1 % error a unit has.
constexpr double kScaleTolerance = 1e-3;

struct Shot {
  double focal_error = 0.0;
  sim::BoardPose pose{};
  sim::NoiseModel noise = sim::NoiseModel::kKinect1;
  int frames = 4;  // averaged (the tolerance does not count on the averaging)
};

// The per-pixel mean depth of `frames` simulated frames of the standard board.
std::vector<float> board_depth(const Shot& s, const BoardTarget& target = {}) {
  sim::KinectParams kp;
  kp.noise = s.noise;
  kp.errors.focal_error = s.focal_error;
  sim::KinectSimulator kinect(kp);
  const sim::BoardScene scene(target, s.pose);
  std::vector<std::uint16_t> raw(static_cast<std::size_t>(kp.intrinsics.width * kp.intrinsics.height));
  DepthAverage avg(kp.intrinsics.width, kp.intrinsics.height);
  for (int i = 0; i < s.frames; ++i) {
    scene.render(kinect, sim::mix_seed(7, static_cast<std::uint64_t>(i)), raw);
    avg.add(raw, DepthEncoding::kKinectDisparity11);
  }
  return avg.mean();
}

void expect_recovers(const Shot& s, int holes = 20) {
  const Intrinsics declared;
  auto cal = calibrate_from_board(board_depth(s), declared, BoardTarget{});
  ASSERT_TRUE(cal) << cal.error().message;
  EXPECT_EQ(cal->holes_found, holes);
  EXPECT_NEAR(cal->scale_x, 1.0 + s.focal_error, kScaleTolerance);
  EXPECT_NEAR(cal->scale_y, 1.0 + s.focal_error, kScaleTolerance);
  EXPECT_NEAR(cal->calibrated.fx, declared.fx * (1.0 + s.focal_error), kScaleTolerance * declared.fx);
  EXPECT_EQ(cal->calibrated.cx, declared.cx);
  EXPECT_EQ(cal->calibrated.cy, declared.cy);
  EXPECT_LT(cal->scale_x_se, kScaleTolerance);
  EXPECT_NEAR(cal->board_distance_m, s.pose.distance_m, 0.01);
  // Undone, the pairs' lengths match the board's spacing to a fraction of a millimetre.
  EXPECT_LT(cal->spacing_rms_calibrated_m, 0.0005);
  if (std::abs(s.focal_error) >= 0.005) {
    // With the declared intrinsics a pair of length L errs by about |F| L (L up to 0.5 m).
    EXPECT_GT(cal->spacing_rms_declared_m, 0.1 * std::abs(s.focal_error) * 0.5);
  }
}

TEST(BoardCalibration, RecoversAUnitsFocalLengths) {
  for (const double f : {0.0, 0.01, -0.015}) {
    SCOPED_TRACE(f);
    Shot s;
    s.focal_error = f;
    s.pose.distance_m = 0.8;
    expect_recovers(s);
  }
}

TEST(BoardCalibration, HoldsFartherAndTurnedInItsPlane) {
  Shot s;
  s.focal_error = 0.01;
  s.pose.distance_m = 1.1;
  s.pose.yaw_deg = -15.0;
  s.pose.roll_deg = 25.0;
  expect_recovers(s);
}

TEST(BoardCalibration, HoldsOnGeometryAlone) {
  Shot s;
  s.focal_error = 0.01;
  s.noise = sim::NoiseModel::kNone;
  s.frames = 1;
  expect_recovers(s);
}

TEST(BoardCalibration, UsesTheHolesInViewWhenTheBoardIsCut) {
  Shot s;
  s.focal_error = 0.01;
  s.pose.distance_m = 0.5;  // the board (0.6 x 0.5 m) is wider than the view (0.56 m at 0.5 m)
  const Intrinsics declared;
  auto cal = calibrate_from_board(board_depth(s), declared, BoardTarget{});
  ASSERT_TRUE(cal) << cal.error().message;
  EXPECT_LT(cal->holes_found, 20);
  EXPECT_GE(cal->holes_found, 6);
  EXPECT_NEAR(cal->scale_x, 1.01, kScaleTolerance);
  EXPECT_NEAR(cal->scale_y, 1.01, kScaleTolerance);
}

TEST(BoardCalibration, RefusesWhatIsNotTheBoard) {
  const Intrinsics K;
  Shot s;
  s.pose.distance_m = 0.8;
  const std::vector<float> depth = board_depth(s);
  // The wrong spacing: 60 mm (the holes fall between the grid's places), 50 mm (every index
  // doubles: more places than the board has), 200 mm (two holes on one place).
  for (const double spacing : {0.06, 0.05, 0.2}) {
    BoardTarget t;
    t.spacing_m = spacing;
    t.hole_diameter_m = 0.04;
    auto cal = calibrate_from_board(depth, K, t);
    ASSERT_FALSE(cal) << spacing;
    EXPECT_EQ(cal.error().code, ErrorCode::kNotFound);
    EXPECT_NE(cal.error().message.find("spacing"), std::string::npos) << cal.error().message;
  }
  // Holes of another size are not this board's (their area is (50 / 30)^2 = 2.8 times the
  // expected, beyond max_hole_area).
  BoardTarget other;
  other.hole_diameter_m = 0.03;
  auto o = calibrate_from_board(depth, K, other);
  ASSERT_FALSE(o);
  EXPECT_NE(o.error().message.find("hole(s) of 30 mm"), std::string::npos) << o.error().message;
  // A flat wall alone, nothing at all, the wrong size.
  std::vector<float> wall(depth.size(), 1.5f);
  auto w = calibrate_from_board(wall, K, BoardTarget{});
  ASSERT_FALSE(w);
  EXPECT_EQ(w.error().code, ErrorCode::kNotFound);
  auto none = calibrate_from_board(std::vector<float>(depth.size(), 0.0f), K, BoardTarget{});
  ASSERT_FALSE(none);
  EXPECT_EQ(none.error().code, ErrorCode::kNotFound);
  auto small = calibrate_from_board(std::vector<float>(100, 1.0f), K, BoardTarget{});
  ASSERT_FALSE(small);
  EXPECT_EQ(small.error().code, ErrorCode::kInvalidArgument);
  BoardTarget bad;
  bad.hole_diameter_m = 0.12;  // wider than the spacing
  EXPECT_FALSE(calibrate_from_board(depth, K, bad));
}

TEST(DepthAverage, CountsAPixelWhereEnoughFramesGaveData) {
  DepthAverage avg(4, 1);
  const std::uint16_t a = 600, b = 700, none = kKinectNoData;
  const std::vector<std::uint16_t> f1{a, a, none, none}, f2{b, none, none, a}, f3{b, none, a, none};
  avg.add(f1, DepthEncoding::kKinectDisparity11);
  avg.add(f2, DepthEncoding::kKinectDisparity11);
  avg.add(f3, DepthEncoding::kKinectDisparity11);
  const std::vector<float> m = avg.mean(0.5);  // at least 1.5 of 3 frames: two
  EXPECT_NEAR(m[0], (kinect_raw_to_metres(a) + 2.0 * kinect_raw_to_metres(b)) / 3.0, 1e-6);
  EXPECT_EQ(m[1], 0.0f);
  EXPECT_EQ(m[2], 0.0f);
  EXPECT_EQ(m[3], 0.0f);
  EXPECT_NEAR(avg.mean(0.3)[1], kinect_raw_to_metres(a), 1e-6);
  const std::vector<std::uint16_t> mm{800, 0, 0, 0};
  DepthAverage avg_mm(4, 1);
  avg_mm.add(mm, DepthEncoding::kMillimetres);
  EXPECT_NEAR(avg_mm.mean()[0], 0.8, 1e-6);
  EXPECT_EQ(avg_mm.mean()[1], 0.0f);
}

// The simulated board is the plate less its holes: area, and flat.
TEST(HoleBoard, IsAPlateLessItsHoles) {
  const BoardTarget t;
  const int segments = 48;
  const TriMesh m = sim::make_hole_board(t, 0.05, segments);
  double area = 0.0;
  for (const Face& f : m.faces) {
    const Vec3 &a = m.vertices[static_cast<std::size_t>(f[0])], &b = m.vertices[static_cast<std::size_t>(f[1])],
               &c = m.vertices[static_cast<std::size_t>(f[2])];
    area += 0.5 * (b - a).cross(c - a).norm();
    EXPECT_EQ(a.z(), 0.0);
  }
  area *= 0.5;  // both windings
  const double r = 0.5 * t.hole_diameter_m;
  const double polygon = 0.5 * segments * r * r * std::sin(2.0 * std::numbers::pi / segments);
  const double plate = (t.columns * t.spacing_m + 0.1) * (t.rows * t.spacing_m + 0.1);
  EXPECT_NEAR(area, plate - t.columns * t.rows * polygon, 1e-12);
}

}  // namespace
}  // namespace fm::calib
