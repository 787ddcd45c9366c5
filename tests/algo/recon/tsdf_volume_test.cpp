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
  TsdfVolume vol(VolumeConfig{40, 0.004f, 0.016f, 64});
  EXPECT_EQ(vol.memory_bytes(), 40u * 40u * 40u * 4u);
  vol.place(Vec3f(0.0f, 0.0f, 0.8f));
  const float z_plane = 0.8013f;  // between voxel centres
  const std::vector<float> depth = test::plane_depth(li, z_plane);
  const int updated = vol.integrate(depth, li, Pose::Identity());
  EXPECT_GT(updated, 40 * 40 * 5);
  for (const int i : {5, 20, 34}) {
    for (const int j : {5, 20, 34}) EXPECT_NEAR(column_zero_crossing(vol, i, j), z_plane, 1e-4f);
  }
  // Voxels beyond the truncation behind the plane are never seen.
  EXPECT_EQ(vol.voxel(20, 20, 39).weight, 0);
  // The same frame again changes the values by rounding only.
  const Voxel before = vol.voxel(20, 20, 20);
  (void)vol.integrate(depth, li, Pose::Identity());
  EXPECT_NEAR(voxel_tsdf(vol.voxel(20, 20, 20)), voxel_tsdf(before), 1e-4f);
  EXPECT_EQ(vol.voxel(20, 20, 20).weight, 2);
}

TEST(TsdfVolume, PoseMovesTheIntegratedSurface) {
  const LevelIntrinsics li = level_intrinsics(Intrinsics{}, 0, true);
  TsdfVolume vol(VolumeConfig{40, 0.004f, 0.016f, 64});
  vol.place(Vec3f(0.0f, 0.0f, 0.8f));
  Pose T_world_cam = Pose::Identity();
  T_world_cam.translation() = Vec3f(0.0f, 0.0f, 0.01f);  // camera 1 cm further along +z
  (void)vol.integrate(test::plane_depth(li, 0.79f), li, T_world_cam);
  EXPECT_NEAR(column_zero_crossing(vol, 20, 20), 0.80f, 1e-4f);
}

TEST(TsdfVolume, TrilinearSampleAndGradient) {
  const LevelIntrinsics li = level_intrinsics(Intrinsics{}, 0, true);
  TsdfVolume vol(VolumeConfig{40, 0.004f, 0.016f, 64});
  vol.place(Vec3f(0.0f, 0.0f, 0.8f));
  (void)vol.integrate(test::plane_depth(li, 0.8013f), li, Pose::Identity());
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

}  // namespace
}  // namespace fm::recon
