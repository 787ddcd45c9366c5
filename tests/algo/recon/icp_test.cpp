#include "algo/recon/icp.h"

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "algo/recon/head_roi.h"
#include "recon_scenes.h"

namespace fm::recon {
namespace {


// Frame A of the head fused at the identity and raycast: the model ICP tracks against. The
// bilateral-filtered depth is fused (the pipeline fuses the raw one), so that the model and an
// identical frame agree exactly and the tests see ICP alone, not the 1.9 mm quantisation steps
// a single raw frame leaves in the model (with raw fusion: 0.33 mm / 0.11 deg on identical
// frames).
struct Fixture {
  ReconstructorConfig cfg = [] {
    ReconstructorConfig c = test::small_config();
    c.volume = VolumeConfig{128, 0.002f, 0.008f, 64};  // the default voxels, a 0.256 m cube
    return c;
  }();
  FramePyramid frame{cfg.intrinsics, cfg.preprocess};
  TsdfVolume volume{cfg.volume};
  ModelPyramid model{cfg.intrinsics, cfg.raycast.level};
  IcpWorkspace ws{cfg.intrinsics};
  DepthTiles tiles{cfg.intrinsics.width, cfg.intrinsics.height};

  explicit Fixture(const std::vector<std::uint16_t>& raw_a) {
    const HeadRoi roi = load(raw_a);
    volume.place(roi.centre_cam);
    (void)volume.integrate(frame.filtered_m(0), frame.intrinsics(0), Pose::Identity(), tiles);
    raycast(volume, Pose::Identity(), cfg.raycast, model);
  }
  HeadRoi load(const std::vector<std::uint16_t>& raw) {
    frame.load_raw(raw);
    const HeadRoi roi = find_head_roi(frame.depth_m(), frame.intrinsics(0), cfg.roi);
    EXPECT_TRUE(roi.found);
    (void)frame.mask_outside_sphere(roi.centre_cam, roi.radius_m);
    frame.build_levels();
    (void)frame.drop_points_below(roi.centre_cam.y() + cfg.roi.track_below_centre_m);
    return roi;
  }
  IcpResult track(const std::vector<std::uint16_t>& raw_b) {
    (void)load(raw_b);
    return icp_track(cfg.icp, model, frame, Pose::Identity(), volume.centre(), ws);
  }
};

Eigen::Isometry3d motion(double yaw_deg, double pitch_deg, const Vec3& t) {
  Eigen::Isometry3d d = Eigen::Isometry3d::Identity();
  d.linear() = (Eigen::AngleAxisd(yaw_deg * std::numbers::pi / 180, Vec3::UnitY()) * Eigen::AngleAxisd(pitch_deg * std::numbers::pi / 180, Vec3::UnitX()))
                   .toRotationMatrix();
  d.translation() = t;
  return d;
}

// Rotation error, and translation error measured where it matters: the displacement of the head
// centre (pivot, world frame) between the estimated and the true pose.
void expect_pose_near(const Pose& est, const Eigen::Isometry3d& truth, const Vec3f& pivot_world, double max_m,
                      double max_deg) {
  const Pose T = truth.cast<float>();
  const Pose err = T.inverse() * est;
  const Vec3f c_cam = T.inverse() * pivot_world;
  const double deg = rotation_angle_rad(err) * 180.0 / std::numbers::pi, mm = (est * c_cam - pivot_world).norm() * 1e3;
  std::printf("pose error %.3f mm, %.3f deg\n", mm, deg);
  EXPECT_LT(mm, max_m * 1e3);
  EXPECT_LT(deg, max_deg);
}

TEST(Icp, IdenticalFramesGiveTheIdentity) {
  const Eigen::Isometry3d T0 = test::first_T_cam_head();
  const std::vector<std::uint16_t> raw = test::render_head(T0, sim::NoiseModel::kNone, 3);
  Fixture fx(raw);
  const IcpResult r = fx.track(raw);
  EXPECT_EQ(r.quality, TrackQuality::kGood) << track_quality_name(r.quality);
  std::printf("identical: rms %.3f mm, inliers %d (%.2f), %d iterations\n", r.rms_m * 1e3, r.inliers,
              r.inlier_ratio, r.iterations);
  // The model is cast at half resolution (RaycastParams::level 1), so a frame point meets the
  // model plane of a point up to one full-resolution pixel away (s = 1.4 mm at 0.8 m): on the
  // nose (curvature radius R ~ 10 mm) that plane is off by up to s^2 / 2R ~ 0.1 mm, which over
  // the face's ~60 mm lever tilts the fit by up to ~0.1 deg.
  expect_pose_near(r.T_world_cam, Eigen::Isometry3d::Identity(), fx.volume.centre(), 1e-4, 0.1);
}

TEST(Icp, RecoversAKnownSmallMotion) {
  const Eigen::Isometry3d T0 = test::first_T_cam_head();
  Fixture fx(test::render_head(T0, sim::NoiseModel::kNone, 1));
  const Eigen::Isometry3d delta = motion(3.0, -1.5, Vec3(0.004, -0.002, 0.003));  // head frame
  const IcpResult r = fx.track(test::render_head(T0 * delta, sim::NoiseModel::kNone, 2));
  EXPECT_EQ(r.quality, TrackQuality::kGood) << track_quality_name(r.quality);
  std::printf("known motion: rms %.3f mm, inliers %d (%.2f), %d iterations\n", r.rms_m * 1e3, r.inliers,
              r.inlier_ratio, r.iterations);
  // world = camera A carried by the head: T_world_cam = T0 delta^-1 T0^-1.
  expect_pose_near(r.T_world_cam, T0 * delta.inverse() * T0.inverse(), fx.volume.centre(), 0.001, 0.2);
}

TEST(Icp, AFarJumpIsLostAndKeepsTheInitialPose) {
  const Eigen::Isometry3d T0 = test::first_T_cam_head();
  Fixture fx(test::render_head(T0, sim::NoiseModel::kNone, 1));
  const IcpResult r = fx.track(test::render_head(T0 * motion(25.0, 0.0, Vec3(0.05, 0.0, 0.0)), sim::NoiseModel::kNone, 2));
  EXPECT_EQ(r.quality, TrackQuality::kLost) << track_quality_name(r.quality);
  EXPECT_TRUE(r.T_world_cam.isApprox(Pose::Identity()));
}

}  // namespace
}  // namespace fm::recon
