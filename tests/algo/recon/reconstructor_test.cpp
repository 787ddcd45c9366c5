#include "algo/recon/reconstructor.h"

#include <algorithm>
#include <numbers>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <new>
#include <random>

#include <gtest/gtest.h>

#include "algo/mesh/closest_point.h"
#include "recon_scenes.h"

// A counting global operator new (STYLE G5): counts only while g_count_allocations is set.
namespace {
std::atomic<bool> g_count_allocations{false};
std::atomic<long> g_allocations{0};
}  // namespace

// g++ 12 flags free() in a replaced operator delete as "mismatched" once it inlines the pair:
// a false positive for a malloc-based replacement (the standard's own example).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void* operator new(std::size_t n) {
  if (g_count_allocations.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
#pragma GCC diagnostic pop

namespace fm::recon {
namespace {


// A head turning +-12 deg over 24 frames (about the angular speed of the real protocol's
// +-40 deg over 150 frames), Kinect v1 noise, wall behind.
const test::Session& turn_session() {
  static const test::Session s = [] {
    sim::AcquisitionParams acq;
    acq.frames = 24;
    acq.yaw_deg = 12.0;
    acq.seed = 5;
    return test::render_session(acq, sim::NoiseModel::kKinect1);
  }();
  return s;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

TEST(Reconstructor, TracksASimulatedTurn) {
  const test::Session& s = turn_session();
  Reconstructor rec(test::small_config());
  std::vector<double> rot_deg, trans_mm;
  int lost = 0, fused = 0;
  for (std::size_t k = 0; k < s.frames.size(); ++k) {
    const FrameResult r = rec.process_frame(s.frames[k]);
    ASSERT_TRUE(r.head_found) << k;
    lost += r.quality == TrackQuality::kLost ? 1 : 0;
    fused += r.fused ? 1 : 0;
    // Rotation error, and the displacement of the head centre (volume centre) between the
    // estimated and the true pose (the camera-origin translation would add 14 mm per degree).
    const Pose truth = test::true_T_world_cam(s, k).cast<float>();
    const Pose err = truth.inverse() * r.T_world_cam;
    const Vec3f c = rec.volume().centre();
    rot_deg.push_back(rotation_angle_rad(err) * 180.0 / std::numbers::pi);
    trans_mm.push_back((r.T_world_cam * (truth.inverse() * c) - c).norm() * 1e3);
    std::printf("frame %2zu: %s fused %d rms %.2f mm inliers %5d (%.2f) it %2d | err %.3f deg %.3f mm\n", k,
                track_quality_name(r.quality), r.fused ? 1 : 0, r.icp.rms_m * 1e3, r.icp.inliers,
                r.icp.inlier_ratio, r.icp.iterations, rot_deg.back(), trans_mm.back());
  }
  const double med_rot = median(rot_deg), med_trans = median(trans_mm);
  std::printf("turn: median error %.3f deg, %.3f mm; max %.3f deg, %.3f mm; %d lost, %d fused\n", med_rot, med_trans,
              *std::max_element(rot_deg.begin(), rot_deg.end()), *std::max_element(trans_mm.begin(), trans_mm.end()),
              lost, fused);
  EXPECT_EQ(lost, 0);
  EXPECT_LT(med_rot, 1.0);
  EXPECT_LT(med_trans, 2.0);

  // The oriented points lie on the true head surface (head mesh placed in the world frame).
  std::vector<Vec3> pts, nrm;
  rec.extract_points(pts, nrm);
  ASSERT_GT(pts.size(), 5000u);
  ASSERT_EQ(pts.size(), nrm.size());
  const Eigen::Isometry3d T_world_head = s.T_cam_head[0] * Eigen::Isometry3d::Identity();
  const Eigen::Isometry3d T_world_out = rec.T_head_world().inverse();
  TriMesh truth = test::test_head().mesh;
  transform_mesh(truth, T_world_head.linear(), T_world_head.translation());
  std::vector<double> dist;
  int outward = 0, checked = 0;
  for (std::size_t i = 0; i < pts.size(); i += pts.size() / 40) {
    const ClosestPoint cp = closest_point_on_mesh(truth, T_world_out * pts[i]);
    dist.push_back(cp.distance * 1e3);
    // Outward normal: moving along it leaves the head (farther from the head's centre).
    const Vec3 c = T_world_head.translation();
    outward += (T_world_out.linear() * nrm[i]).dot(T_world_out * pts[i] - c) > 0 ? 1 : 0;
    ++checked;
  }
  std::printf("%zu points; distance to the true surface (sample of %d): median %.2f mm, max %.2f mm\n", pts.size(),
              checked, median(dist), *std::max_element(dist.begin(), dist.end()));
  EXPECT_LT(median(dist), 1.5);
  EXPECT_GE(outward, checked * 9 / 10);
  // Head frame: +y up, +z out of the face: the nose tip (most anterior) is in front, near the middle.
  const auto front = std::max_element(pts.begin(), pts.end(), [](const Vec3& a, const Vec3& b) { return a.z() < b.z(); });
  EXPECT_GT(front->z(), 0.05);
  EXPECT_LT(std::fabs(front->x()), 0.02);
}

TEST(Reconstructor, ProcessFrameAllocatesNothingAfterWarmUp) {
  const test::Session& s = turn_session();
  Reconstructor rec(test::small_config());
  for (std::size_t k = 0; k < 2; ++k) (void)rec.process_frame(s.frames[k]);
  g_allocations = 0;
  for (std::size_t k = 2; k < 6; ++k) {
    g_count_allocations = true;
    const FrameResult r = rec.process_frame(s.frames[k]);
    g_count_allocations = false;
    EXPECT_TRUE(r.fused) << k;
  }
  EXPECT_EQ(g_allocations.load(), 0);
}

TEST(Reconstructor, TwoRunsGiveBitIdenticalPoints) {
  const test::Session& s = turn_session();
  std::vector<Vec3> p1, n1, p2, n2;
  for (int run = 0; run < 2; ++run) {
    Reconstructor rec(test::small_config());
    for (std::size_t k = 0; k < 8; ++k) (void)rec.process_frame(s.frames[k]);
    rec.extract_points(run == 0 ? p1 : p2, run == 0 ? n1 : n2);
  }
  ASSERT_EQ(p1.size(), p2.size());
  ASSERT_FALSE(p1.empty());
  EXPECT_EQ(std::memcmp(p1.data(), p2.data(), p1.size() * sizeof(Vec3)), 0);
  EXPECT_EQ(std::memcmp(n1.data(), n2.data(), n1.size() * sizeof(Vec3)), 0);
}

TEST(Reconstructor, ALostFrameIsNotFusedAndTrackingRecovers) {
  const test::Session& s = turn_session();
  Reconstructor rec(test::small_config());
  for (std::size_t k = 0; k < 5; ++k) (void)rec.process_frame(s.frames[k]);
  const int fused_before = rec.frames_fused();
  const FrameResult good = rec.process_frame(s.frames[5]);
  ASSERT_EQ(good.quality, TrackQuality::kGood);
  const FrameResult jump = rec.process_frame(s.frames[18]);  // yaw +12 -> -12 deg in one frame
  EXPECT_EQ(jump.quality, TrackQuality::kLost);
  EXPECT_FALSE(jump.fused);
  EXPECT_TRUE(jump.T_world_cam.isApprox(good.T_world_cam));  // the last good pose is kept
  EXPECT_EQ(rec.frames_fused(), fused_before + 1);
  const FrameResult back = rec.process_frame(s.frames[6]);  // the head comes back
  EXPECT_EQ(back.quality, TrackQuality::kGood);
  EXPECT_TRUE(back.fused);
}

// The path of a caller that finds the head itself (algo/pose): the ROI stand-in prepares the
// frame here, and the guide carries the true head pose turned by a small error (the pose
// estimator's: up to 2 deg and 3 mm per frame, so the seed's own error is up to twice that).
FrameResult process_guided(Reconstructor& rec, const std::vector<std::uint16_t>& raw, const Eigen::Isometry3d* T_cam_head,
                           std::mt19937& rng, bool trusted = true) {
  FramePyramid& f = rec.frame_to_prepare();
  f.convert_raw(raw);
  const HeadRoi roi = find_head_roi(f.converted_m(), f.intrinsics(0), rec.config().roi);
  EXPECT_TRUE(roi.found);
  (void)f.keep_sphere(roi.centre_cam, roi.radius_m);
  f.build_levels();
  HeadGuide g{.centre_cam = roi.centre_cam, .trusted = trusted};
  if (T_cam_head != nullptr) {
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    const Vec3 axis = Vec3(u(rng), u(rng), u(rng)).normalized();
    const Eigen::AngleAxisd err(2.0 * std::numbers::pi / 180.0, axis);
    Eigen::Isometry3d T = *T_cam_head;
    T.linear() = T.linear() * err.toRotationMatrix();
    T.translation() += 0.003 * Vec3(u(rng), u(rng), u(rng)).normalized();
    g.has_pose = true;
    g.T_cam_head = T.cast<float>();
  }
  return rec.process_prepared(g);
}

TEST(Reconstructor, HeadPoseReseedsTrackingAfterAJump) {
  const test::Session& s = turn_session();
  std::mt19937 rng(17);
  for (const bool with_pose : {false, true}) {
    SCOPED_TRACE(with_pose ? "with the head pose" : "without");
    Reconstructor rec(test::small_config());
    for (std::size_t k = 0; k < 6; ++k) {
      const FrameResult r = process_guided(rec, s.frames[k], with_pose ? &s.T_cam_head[k] : nullptr, rng);
      ASSERT_NE(r.quality, TrackQuality::kLost) << k;
      EXPECT_FALSE(r.reseeded);
    }
    // yaw +12 -> -12 deg between frame 5 and 18: beyond ICP's jump limit (10 deg) from frame 5.
    for (std::size_t k = 18; k < 21; ++k) {
      const FrameResult r = process_guided(rec, s.frames[k], with_pose ? &s.T_cam_head[k] : nullptr, rng);
      if (!with_pose) {
        EXPECT_EQ(r.quality, TrackQuality::kLost) << k;
        continue;
      }
      ASSERT_NE(r.quality, TrackQuality::kLost) << k;
      EXPECT_EQ(r.reseeded, k == 18) << k;  // once tracking holds, ICP starts from its own last pose again
      EXPECT_TRUE(r.fused);
      // ICP, not the seed, sets the pose: the error is well below the seed's (2 x 2 deg).
      const Pose err = test::true_T_world_cam(s, k).cast<float>().inverse() * r.T_world_cam;
      EXPECT_LT(rotation_angle_rad(err) * 180.0 / std::numbers::pi, 1.0) << k;
    }
  }
}

TEST(Reconstructor, UntrustedFramesAreNotFused) {
  const test::Session& s = turn_session();
  std::mt19937 rng(3);
  Reconstructor rec(test::small_config());
  const FrameResult first = process_guided(rec, s.frames[0], &s.T_cam_head[0], rng, false);
  EXPECT_FALSE(first.fused);
  EXPECT_FALSE(rec.initialized());  // the volume waits for a trusted frame
  ASSERT_TRUE(process_guided(rec, s.frames[1], &s.T_cam_head[1], rng).fused);
  const FrameResult untrusted = process_guided(rec, s.frames[2], &s.T_cam_head[2], rng, false);
  EXPECT_NE(untrusted.quality, TrackQuality::kLost);  // tracked ...
  EXPECT_FALSE(untrusted.fused);                     // ... but not fused
  EXPECT_EQ(rec.frames_fused(), 1);
}

TEST(Reconstructor, NoHeadMeansNothingHappens) {
  Reconstructor rec(test::small_config());
  const std::vector<std::uint16_t> empty(640 * 480, kKinectNoData);
  const FrameResult r = rec.process_frame(empty);
  EXPECT_FALSE(r.head_found);
  EXPECT_FALSE(r.fused);
  EXPECT_FALSE(rec.initialized());
  std::vector<Vec3> p, n;
  rec.extract_points(p, n);
  EXPECT_TRUE(p.empty());
}

}  // namespace
}  // namespace fm::recon
