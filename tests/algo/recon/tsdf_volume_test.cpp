#include "algo/recon/tsdf_volume.h"

#include <cmath>

#include <gtest/gtest.h>

#include "recon_scenes.h"

namespace fm::recon {
namespace {

TEST(TsdfKernel, RunningAverageCappedWeightAndOcclusion) {
  Voxel v;
  EXPECT_TRUE(update_voxel(v, 0.004f, 0.008f, 3));
  EXPECT_NEAR(voxel_tsdf(v), 0.5f, 1e-4f);
  EXPECT_TRUE(update_voxel(v, -0.004f, 0.008f, 3));
  EXPECT_NEAR(voxel_tsdf(v), 0.0f, 1e-4f);
  EXPECT_EQ(v.weight, 2);
  EXPECT_TRUE(update_voxel(v, 1.0f, 0.008f, 3));  // far in front: truncated to +1
  EXPECT_NEAR(voxel_tsdf(v), 1.0f / 3.0f, 1e-4f);
  EXPECT_TRUE(update_voxel(v, 0.0f, 0.008f, 3));
  EXPECT_EQ(v.weight, 3);                          // capped
  const Voxel before = v;
  EXPECT_FALSE(update_voxel(v, -0.009f, 0.008f, 3));  // occluded: untouched
  EXPECT_EQ(v.tsdf, before.tsdf);
  EXPECT_EQ(v.weight, before.weight);
}

TEST(TsdfKernel, IntegratingTheSameValueNeverFlipsTheSign) {
  for (const float sdf : {-0.0079f, -0.003f, -1e-5f, 1e-5f, 0.002f, 0.02f}) {
    Voxel v;
    update_voxel(v, sdf, 0.008f, 64);
    const bool positive = voxel_tsdf(v) > 0.0f;
    for (int i = 0; i < 100; ++i) {
      update_voxel(v, sdf, 0.008f, 64);
      EXPECT_EQ(voxel_tsdf(v) > 0.0f, positive) << sdf;
    }
  }
}

// The zero crossing along the central column of voxels, metres (NaN if none).
float column_zero_crossing(const TsdfVolume& vol, int i, int j) {
  for (int k = 0; k + 1 < vol.resolution(); ++k) {
    const Voxel &a = vol.voxel(i, j, k), &b = vol.voxel(i, j, k + 1);
    if (a.weight == 0 || b.weight == 0) continue;
    const float fa = voxel_tsdf(a), fb = voxel_tsdf(b);
    if (fa > 0.0f && fb <= 0.0f) {
      return vol.voxel_centre(i, j, k).z() + zero_crossing_fraction(fa, fb) * vol.voxel_size_m();
    }
  }
  return std::nanf("");
}

TEST(TsdfVolume, FrontoParallelPlaneIsZeroOnThePlane) {
  const Intrinsics intr;
  const LevelIntrinsics li = level_intrinsics(intr, 0, true);
  DepthTiles tiles(li.width, li.height);
  TsdfVolume vol(VolumeConfig{40, 0.004f, 0.016f, 64});
  EXPECT_EQ(vol.memory_bytes(), 40u * 40u * 40u * 4u + 5u * 5u * 5u);  // voxels + block flags
  vol.place(Vec3f(0.0f, 0.0f, 0.8f));
  const float z_plane = 0.8013f;  // between voxel centres
  const std::vector<float> depth = test::plane_depth(li, z_plane);
  const int updated = vol.integrate(depth, li, Pose::Identity(), tiles);
  EXPECT_GT(updated, 40 * 40 * 5);
  for (const int i : {5, 20, 34}) {
    for (const int j : {5, 20, 34}) EXPECT_NEAR(column_zero_crossing(vol, i, j), z_plane, 1e-4f);
  }
  // Voxels beyond the truncation behind the plane are never seen.
  EXPECT_EQ(vol.voxel(20, 20, 39).weight, 0);
  // The same frame again changes the values by rounding only.
  const Voxel before = vol.voxel(20, 20, 20);
  (void)vol.integrate(depth, li, Pose::Identity(), tiles);
  EXPECT_NEAR(voxel_tsdf(vol.voxel(20, 20, 20)), voxel_tsdf(before), 1e-4f);
  EXPECT_EQ(vol.voxel(20, 20, 20).weight, 2);
}

TEST(TsdfVolume, PoseMovesTheIntegratedSurface) {
  const LevelIntrinsics li = level_intrinsics(Intrinsics{}, 0, true);
  DepthTiles tiles(li.width, li.height);
  TsdfVolume vol(VolumeConfig{40, 0.004f, 0.016f, 64});
  vol.place(Vec3f(0.0f, 0.0f, 0.8f));
  Pose T_world_cam = Pose::Identity();
  T_world_cam.translation() = Vec3f(0.0f, 0.0f, 0.01f);  // camera 1 cm further along +z
  (void)vol.integrate(test::plane_depth(li, 0.79f), li, T_world_cam, tiles);
  EXPECT_NEAR(column_zero_crossing(vol, 20, 20), 0.80f, 1e-4f);
}

TEST(TsdfVolume, TrilinearSampleAndGradient) {
  const LevelIntrinsics li = level_intrinsics(Intrinsics{}, 0, true);
  DepthTiles tiles(li.width, li.height);
  TsdfVolume vol(VolumeConfig{40, 0.004f, 0.016f, 64});
  vol.place(Vec3f(0.0f, 0.0f, 0.8f));
  (void)vol.integrate(test::plane_depth(li, 0.8013f), li, Pose::Identity(), tiles);
  float f = 1;
  ASSERT_TRUE(vol.sample(Vec3f(0.01f, -0.02f, 0.8013f), f));
  EXPECT_NEAR(f, 0.0f, 1e-3f);
  ASSERT_TRUE(vol.sample(Vec3f(0.0f, 0.0f, 0.7953f), f));
  EXPECT_NEAR(f, 0.006f / 0.016f, 1e-3f);
  Vec3f g;
  ASSERT_TRUE(vol.gradient(Vec3f(0.0f, 0.0f, 0.8013f), g));
  EXPECT_NEAR(g.normalized().z(), -1.0f, 1e-4f);
  EXPECT_FALSE(vol.sample(Vec3f(0.0f, 0.0f, 0.5f), f));  // outside the cube
}

// The block culling is conservative: after one frame of a sphere seen from a rotated pose, every
// voxel within the truncation band of the depth its centre projects to has been updated, and
// no block holding such a voxel is flagged as empty for the raycast.
TEST(TsdfVolume, CullingKeepsEveryVoxelOfTheBand) {
  const LevelIntrinsics li = level_intrinsics(Intrinsics{}, 0, true);
  DepthTiles tiles(li.width, li.height);
  const Vec3f centre(0.01f, -0.02f, 0.8f);
  TsdfVolume vol(VolumeConfig{60, 0.004f, 0.012f, 64});
  vol.place(Vec3f(0.0f, 0.0f, 0.8f));
  Pose T_world_cam = Pose::Identity();
  T_world_cam.linear() = (Eigen::AngleAxisf(0.3f, Vec3f::UnitY()) * Eigen::AngleAxisf(-0.2f, Vec3f::UnitX())).toRotationMatrix();
  T_world_cam.translation() = Vec3f(0.0f, 0.0f, 0.8f) - T_world_cam.linear() * Vec3f(0.0f, 0.0f, 0.8f);
  const std::vector<float> depth = test::sphere_depth(li, centre, 0.09f);
  (void)vol.integrate(depth, li, T_world_cam, tiles);
  EXPECT_LT(vol.blocks_visited(), vol.blocks_per_side() * vol.blocks_per_side() * vol.blocks_per_side() / 2);
  const Pose T_cam_world = T_world_cam.inverse();
  int band = 0, missed = 0;
  for (int k = 0; k < 60; ++k) {
    for (int j = 0; j < 60; ++j) {
      for (int i = 0; i < 60; ++i) {
        const Vec3f p = T_cam_world * vol.voxel_centre(i, j, k);
        const float uf = li.fx * p.x() / p.z() + li.cx, vf = li.fy * p.y() / p.z() + li.cy;
        if (!(uf >= -0.5f && vf >= -0.5f && uf < static_cast<float>(li.width) - 0.5f && vf < static_cast<float>(li.height) - 0.5f)) continue;
        const float d = depth[static_cast<std::size_t>(vf + 0.5f) * static_cast<std::size_t>(li.width) + static_cast<std::size_t>(uf + 0.5f)];
        if (d <= 0.0f || std::fabs(d - p.z()) > 0.012f) continue;
        ++band;
        const Voxel& v = vol.voxel(i, j, k);
        const bool flagged = vol.block_near_surface(i / TsdfVolume::kBlockVoxels, j / TsdfVolume::kBlockVoxels, k / TsdfVolume::kBlockVoxels);
        if (v.weight == 0 || (v.tsdf < 32767 && !flagged)) ++missed;
      }
    }
  }
  EXPECT_GT(band, 5000);
  EXPECT_EQ(missed, 0) << "of " << band << " band voxels";
}

}  // namespace
}  // namespace fm::recon
