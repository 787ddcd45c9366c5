#include "algo/recon/raycast.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "recon_scenes.h"

namespace fm::recon {
namespace {

TEST(Raycast, FusedPlaneIsReturnedWithinAVoxel) {
  const Intrinsics intr;
  const LevelIntrinsics li = level_intrinsics(intr, 0, true);
  DepthTiles tiles(li.width, li.height);
  TsdfVolume vol(VolumeConfig{50, 0.004f, 0.016f, 64});
  vol.place(Vec3f(0.0f, 0.0f, 0.8f));
  (void)vol.integrate(test::plane_depth(li, 0.8013f), li, Pose::Identity(), tiles);
  ModelPyramid model(intr);
  raycast(vol, Pose::Identity(), RaycastParams{}, model);
  EXPECT_GT(model.hits, 10000);
  int checked = 0;
  for (std::size_t i = 0; i < model.maps[0].vertices.size(); ++i) {
    if (!is_valid(model.maps[0].vertices[i])) continue;
    EXPECT_NEAR(model.maps[0].vertices[i].z(), 0.8013f, 5e-4f);
    EXPECT_NEAR(model.maps[0].normals[i].z(), -1.0f, 1e-3f);
    ++checked;
  }
  EXPECT_EQ(checked, model.hits);
  // Coarser levels subsample level 0.
  EXPECT_EQ(model.maps[2].width, 160);
  const std::size_t c = model.maps[2].index(80, 60);
  ASSERT_TRUE(is_valid(model.maps[2].vertices[c]));
  EXPECT_EQ(model.maps[2].vertices[c], model.maps[0].vertices[model.maps[0].index(320, 240)]);
}

TEST(Raycast, FusedSphereIsReturnedWithinAVoxelFromAnotherPose) {
  const Intrinsics intr;
  const LevelIntrinsics li = level_intrinsics(intr, 0, true);
  DepthTiles tiles(li.width, li.height);
  const Vec3f centre(0.0f, 0.0f, 0.8f);
  const float radius = 0.08f;
  TsdfVolume vol(VolumeConfig{60, 0.004f, 0.012f, 64});
  vol.place(centre);
  // Fuse from three camera positions orbiting the sphere (+-15 deg about the vertical axis).
  for (const float deg : {-15.0f, 0.0f, 15.0f}) {
    Pose T = Pose::Identity();
    T.linear() = Eigen::AngleAxisf(deg * 3.14159265f / 180.0f, Vec3f::UnitY()).toRotationMatrix();
    T.translation() = centre - T.linear() * centre;  // rotate the camera about the sphere centre
    (void)vol.integrate(test::sphere_depth(li, centre, radius), li, T, tiles);
  }
  Pose view = Pose::Identity();
  view.linear() = Eigen::AngleAxisf(0.1f, Vec3f::UnitY()).toRotationMatrix();
  view.translation() = centre - view.linear() * centre;
  ModelPyramid model(intr);
  raycast(vol, view, RaycastParams{}, model);
  EXPECT_GT(model.hits, 8000);  // the sphere covers about pi (57 px)^2 = 10 300 pixels
  std::vector<float> dist_err, normal_err_deg;
  for (std::size_t i = 0; i < model.maps[0].vertices.size(); ++i) {
    const Vec3f& p = model.maps[0].vertices[i];
    if (!is_valid(p)) continue;
    dist_err.push_back(std::fabs((p - centre).norm() - radius));
    const float c = model.maps[0].normals[i].dot((p - centre).normalized());
    normal_err_deg.push_back(std::acos(std::min(1.0f, c)) * 180.0f / 3.14159265f);
  }
  std::sort(dist_err.begin(), dist_err.end());
  std::sort(normal_err_deg.begin(), normal_err_deg.end());
  const auto pct = [](const std::vector<float>& v, double q) { return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))]; };
  std::printf("sphere raycast: %zu hits, |r - R| median %.3f mm, 99%% %.3f mm, max %.3f mm; normal median %.2f deg, "
              "95%% %.2f deg\n",
              dist_err.size(), pct(dist_err, 0.5) * 1e3, pct(dist_err, 0.99) * 1e3, dist_err.back() * 1e3,
              pct(normal_err_deg, 0.5), pct(normal_err_deg, 0.95));
  EXPECT_LT(pct(dist_err, 0.99), vol.voxel_size_m());
  EXPECT_LT(pct(dist_err, 0.5), 0.25f * vol.voxel_size_m());
  EXPECT_LT(pct(normal_err_deg, 0.95), 5.0f);
}

// The guide (the frame just fused from this pose) changes where rays march, not what they find:
// where both casts hit, they hit the same point; the guided cast misses none of the pixels that
// saw the surface. At grazing silhouette rays the guided march, starting near the depth, can
// find a crossing the full march stepped over: such extra hits must lie on the surface too.
TEST(Raycast, GuidedCastFindsWhatTheFullCastFinds) {
  const Intrinsics intr;
  const LevelIntrinsics li = level_intrinsics(intr, 0, true);
  DepthTiles tiles(li.width, li.height);
  const Vec3f centre(0.0f, 0.0f, 0.8f);
  TsdfVolume vol(VolumeConfig{60, 0.004f, 0.012f, 64});
  vol.place(centre);
  const std::vector<float> depth = test::sphere_depth(li, centre, 0.08f);
  (void)vol.integrate(depth, li, Pose::Identity(), tiles);
  for (const int level : {0, 1}) {
    ModelPyramid full(intr, level), guided(intr, level);
    raycast(vol, Pose::Identity(), RaycastParams{}, full);
    raycast(vol, Pose::Identity(), RaycastParams{}, guided, RaycastGuide{depth, &tiles});
    const PointNormalMap& a = full.maps[static_cast<std::size_t>(level)];
    const PointNormalMap& b = guided.maps[static_cast<std::size_t>(level)];
    int both = 0, seen_missed = 0, extra = 0;
    for (int v = 0; v < a.height; ++v) {
      for (int u = 0; u < a.width; ++u) {
        const std::size_t i = a.index(u, v);
        const bool saw = depth[static_cast<std::size_t>(v << level) * static_cast<std::size_t>(li.width) +
                               static_cast<std::size_t>(u << level)] > 0.0f;
        if (is_valid(b.vertices[i])) {
          if (!is_valid(a.vertices[i])) {
            ++extra;
            EXPECT_LT(std::fabs((b.vertices[i] - centre).norm() - 0.08f), vol.voxel_size_m());
            continue;
          }
          ++both;
          // Both refine the crossing linearly between samples at most a voxel apart, placed
          // differently along the ray: they agree to a fraction of a voxel, not exactly.
          EXPECT_LT((a.vertices[i] - b.vertices[i]).norm(), 0.25f * vol.voxel_size_m());
        } else if (saw && is_valid(a.vertices[i])) {
          ++seen_missed;
        }
      }
    }
    // The sphere covers pi (fx R / z)^2 = pi 58^2 ~ 10 500 level-0 pixels, a quarter at level 1;
    // the rim (grazing rays, gradients reaching unseen voxels) loses some.
    EXPECT_GT(both, (level == 0 ? 10500 : 2625) * 7 / 10);
    EXPECT_LT(extra, both / 100);
    EXPECT_EQ(seen_missed, 0);
  }
}

}  // namespace
}  // namespace fm::recon
