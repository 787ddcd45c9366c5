#include "algo/recon/preprocess.h"

#include <cmath>

#include <gtest/gtest.h>

#include "algo/recon/head_roi.h"
#include "recon_scenes.h"

namespace fm::recon {
namespace {

double sd_of_centre(std::span<const float> z, int width, int height) {
  double s = 0, s2 = 0;
  int n = 0;
  for (int v = height / 2 - 50; v < height / 2 + 50; ++v) {
    for (int u = width / 2 - 50; u < width / 2 + 50; ++u) {
      const double d = z[static_cast<std::size_t>(v * width + u)];
      if (d <= 0) continue;
      s += d;
      s2 += d * d;
      ++n;
    }
  }
  const double m = s / n;
  return std::sqrt(s2 / n - m * m);
}

TEST(Preprocess, ConvertsRawToMetresAndDropsNoData) {
  const Intrinsics intr;
  FramePyramid fp(intr, PreprocessParams{});
  std::vector<std::uint16_t> raw = test::plane_raw(intr, 0.8);
  raw[static_cast<std::size_t>(240 * 640 + 320)] = kKinectNoData;
  fp.load_raw(raw);
  EXPECT_EQ(fp.depth_m()[static_cast<std::size_t>(240 * 640 + 320)], 0.0f);
  EXPECT_NEAR(fp.depth_m()[static_cast<std::size_t>(100 * 640 + 100)], 0.8, kinect_depth_step(0.8) / 2);
  EXPECT_EQ(fp.depth_m()[0], 0.0f);  // the image border has no full neighbourhood
}

TEST(Preprocess, RemovesFlyingPixelsBetweenTwoSurfaces) {
  const Intrinsics intr;
  FramePyramid fp(intr, PreprocessParams{});
  std::vector<std::uint16_t> raw = test::plane_raw(intr, 1.5);
  const auto near_raw = static_cast<std::uint16_t>(std::lround(kinect_metres_to_raw(0.8)));
  const auto mid_raw = static_cast<std::uint16_t>(std::lround(kinect_metres_to_raw(1.1)));
  for (int v = 0; v < 480; ++v) {
    for (int u = 0; u < 320; ++u) raw[static_cast<std::size_t>(v * 640 + u)] = near_raw;
    raw[static_cast<std::size_t>(v * 640 + 320)] = mid_raw;  // a column of flying pixels
  }
  fp.load_raw(raw);
  for (int v = 1; v < 479; ++v) {
    EXPECT_EQ(fp.depth_m()[static_cast<std::size_t>(v * 640 + 320)], 0.0f);
    EXPECT_GT(fp.depth_m()[static_cast<std::size_t>(v * 640 + 300)], 0.0f);
    EXPECT_GT(fp.depth_m()[static_cast<std::size_t>(v * 640 + 340)], 0.0f);
  }
}

// The flying-pixel rule, one neighbour at a time (the definition): a valid sample is dropped
// when a valid 3x3 neighbour differs from it by more than flying_jump_rel of its depth; the
// border is never kept.
std::vector<float> flying_pixels_removed(std::span<const float> z, int w, int h, float rel) {
  std::vector<float> out(z.size(), 0.0f);
  for (int v = 1; v + 1 < h; ++v) {
    for (int u = 1; u + 1 < w; ++u) {
      const float c = z[static_cast<std::size_t>(v * w + u)];
      if (c <= 0.0f) continue;
      bool keep = true;
      for (int dv = -1; dv <= 1; ++dv) {
        for (int du = -1; du <= 1; ++du) {
          const float n = z[static_cast<std::size_t>((v + dv) * w + u + du)];
          if (n > 0.0f && std::fabs(n - c) > rel * c) keep = false;
        }
      }
      if (keep) out[static_cast<std::size_t>(v * w + u)] = c;
    }
  }
  return out;
}

// The separable max/min pass gives exactly the definition's pixels, on a noisy head frame and
// on depth made to be hard: random holes, steps just under and over the threshold, lone samples.
TEST(Preprocess, FlyingPixelPassEqualsTheOneNeighbourAtATimeRule) {
  const PreprocessParams params;
  const test::Session s = test::render_session(sim::AcquisitionParams{.frames = 1, .yaw_deg = 40.0}, sim::NoiseModel::kKinect1);
  std::vector<std::vector<std::uint16_t>> frames{s.frames[0]};
  std::uint32_t x = 12345;  // xorshift: a fixed, platform-independent sequence
  auto next = [&x] {
    x ^= x << 13;
    x ^= x >> 17;
    x ^= x << 5;
    return x;
  };
  std::vector<std::uint16_t> hard(640 * 480);
  const auto base = static_cast<int>(std::lround(kinect_metres_to_raw(0.9)));
  for (std::uint16_t& r : hard) {
    const std::uint32_t k = next() % 10;
    // Holes, the base depth, or steps of 1-40 raw units (one raw unit is 0.3 % of depth at 0.9 m,
    // the threshold 3 %: about 10 units).
    r = k == 0 ? kKinectNoData : static_cast<std::uint16_t>(base + (k < 5 ? 0 : static_cast<int>(next() % 40) - 20));
  }
  frames.push_back(hard);
  for (const auto& raw : frames) {
    FramePyramid fp(Intrinsics{}, params);
    fp.load_raw(raw);
    const auto want = flying_pixels_removed(fp.converted_m(), 640, 480, params.flying_jump_rel);
    const auto got = fp.depth_m();
    std::size_t differ = 0, kept = 0;
    for (std::size_t i = 0; i < want.size(); ++i) {
      differ += want[i] != got[i] ? 1u : 0u;
      kept += want[i] > 0.0f ? 1u : 0u;
    }
    EXPECT_EQ(differ, 0u);
    EXPECT_GT(kept, 1000u);
  }
}

TEST(Preprocess, BilateralFilterReducesNoiseOnAPlane) {
  sim::KinectParams kp;
  sim::KinectSimulator sim(kp);
  const std::vector<Vec3> v{Vec3(-2, -2, 0.8), Vec3(2, -2, 0.8), Vec3(2, 2, 0.8), Vec3(-2, 2, 0.8)};
  const std::vector<Face> f{Face{0, 3, 2}, Face{0, 2, 1}};
  const sim::SceneMesh scene{v, f};
  std::vector<std::uint16_t> raw(640 * 480);
  sim.render(std::span<const sim::SceneMesh>(&scene, 1), 7, raw);
  FramePyramid fp(kp.intrinsics, PreprocessParams{});
  fp.load_raw(raw);
  fp.build_levels();
  const double before = sd_of_centre(fp.depth_m(), 640, 480), after = sd_of_centre(fp.filtered_m(0), 640, 480);
  std::printf("plane at 0.8 m: sd %.2f mm raw, %.2f mm filtered\n", before * 1e3, after * 1e3);
  EXPECT_LT(after, 0.4 * before);
}

TEST(Preprocess, PyramidVerticesAndNormalsOfAPlane) {
  const Intrinsics intr;
  FramePyramid fp(intr, PreprocessParams{});
  fp.load_raw(test::plane_raw(intr, 0.8));
  fp.build_levels();
  const float z = fp.depth_m()[static_cast<std::size_t>(240 * 640 + 320)];
  for (int l = 0; l < kPyramidLevels; ++l) {
    const PointNormalMap& m = fp.map(l);
    EXPECT_EQ(m.width, 640 >> l);
    EXPECT_EQ(m.height, 480 >> l);
    const std::size_t i = m.index(m.width / 4, m.height / 3);
    ASSERT_TRUE(is_valid(m.normals[i]));
    EXPECT_NEAR(m.vertices[i].z(), z, 1e-5);
    EXPECT_NEAR(m.normals[i].z(), -1.0f, 1e-5);
    // The level's intrinsics backproject the block centre: x matches level 0 at the same spot.
    const LevelIntrinsics& li = fp.intrinsics(l);
    EXPECT_NEAR(m.vertices[i].x(), (static_cast<float>(m.width / 4) - li.cx) * z / li.fx, 1e-6);
  }
}

// The scalp's strip (mask value 2) is fused, not tracked: its points leave every level's map,
// its depth stays for the TSDF; the rest of the mask keeps both.
TEST(Preprocess, DropsTheMaskedPointsFromTrackingNotFromFusion) {
  const Intrinsics intr;
  FramePyramid fp(intr, PreprocessParams{});
  fp.load_raw(test::plane_raw(intr, 0.8));
  std::vector<std::uint8_t> mask(640 * 480, 0);
  for (int v = 100; v < 380; ++v) {
    for (int u = 100; u < 540; ++u) mask[static_cast<std::size_t>(v * 640 + u)] = v < 200 ? 2 : 1;
  }
  (void)fp.keep_mask(mask);
  fp.build_levels();
  const int before = fp.valid_points();
  const int after = fp.drop_points_masked(mask, 2);
  EXPECT_EQ(after, fp.valid_points());
  EXPECT_NEAR(before - after, 100 * 440, 2 * 440);  // the strip's rows (less their edge normals)
  for (int l = 0; l < kPyramidLevels; ++l) {
    const PointNormalMap& m = fp.map(l);
    const int s = 1 << l;
    EXPECT_FALSE(is_valid(m.vertices[m.index(320 / s, 150 / s)])) << "level " << l;  // in the strip
    EXPECT_TRUE(is_valid(m.normals[m.index(320 / s, 300 / s)])) << "level " << l;    // the face
  }
  EXPECT_GT(fp.depth_m()[static_cast<std::size_t>(150 * 640 + 320)], 0.0f);  // still fused
}

TEST(HeadRoi, FindsTheHeadAndDropsTheWall) {
  const test::Session s = test::render_session(sim::AcquisitionParams{.frames = 1}, sim::NoiseModel::kKinect1);
  FramePyramid fp(Intrinsics{}, PreprocessParams{});
  fp.load_raw(s.frames[0]);
  const HeadRoi roi = find_head_roi(fp.depth_m(), fp.intrinsics(0), HeadRoiParams{});
  ASSERT_TRUE(roi.found);
  const Eigen::Vector3d head_centre = s.T_cam_head[0] * Vec3(0, 0, 0);
  std::printf("ROI centre %.3f %.3f %.3f, head origin %.3f %.3f %.3f (camera frame)\n", roi.centre_cam.x(),
              roi.centre_cam.y(), roi.centre_cam.z(), head_centre.x(), head_centre.y(), head_centre.z());
  EXPECT_LT((roi.centre_cam.cast<double>() - head_centre).norm(), 0.05);
  const int kept = fp.mask_outside_sphere(roi.centre_cam, roi.radius_m);
  EXPECT_GT(kept, 10000);
  int far = 0;
  for (const float z : fp.depth_m()) far += z >= 1.2f ? 1 : 0;
  EXPECT_EQ(far, 0);  // the wall (1.55 m) is gone
}

// The cheap order (flying pixels tested only inside the sphere's image box) must give exactly
// the depth of the full order, on a noisy head frame, and after a frame whose sphere was
// elsewhere (the previous depth box is cleared).
TEST(HeadRoi, KeepSphereEqualsLoadRawThenMask) {
  const test::Session s = test::render_session(sim::AcquisitionParams{.frames = 2, .yaw_deg = 40.0}, sim::NoiseModel::kKinect1);
  FramePyramid full(Intrinsics{}, PreprocessParams{}), cheap(Intrinsics{}, PreprocessParams{});
  for (int round = 0; round < 2; ++round) {
    for (std::size_t f = 0; f < s.frames.size(); ++f) {
      full.load_raw(s.frames[f]);
      const HeadRoi roi = find_head_roi(full.depth_m(), full.intrinsics(0), HeadRoiParams{});
      ASSERT_TRUE(roi.found);
      // Round 1 uses a smaller, shifted sphere: the pixels kept in round 0 must be cleared.
      const Vec3f c = roi.centre_cam + (round == 0 ? Vec3f::Zero() : Vec3f(0.05f, -0.03f, 0.0f));
      const float r = round == 0 ? roi.radius_m : 0.08f;
      const int kept_full = full.mask_outside_sphere(c, r);
      cheap.convert_raw(s.frames[f]);
      const int kept_cheap = cheap.keep_sphere(c, r);
      EXPECT_EQ(kept_cheap, kept_full);
      EXPECT_GT(kept_cheap, 1000);
      const auto a = full.depth_m(), b = cheap.depth_m();
      std::size_t differ = 0;
      for (std::size_t i = 0; i < a.size(); ++i) differ += a[i] != b[i] ? 1u : 0u;
      EXPECT_EQ(differ, 0u) << "round " << round << " frame " << f;
    }
  }
}

}  // namespace
}  // namespace fm::recon
