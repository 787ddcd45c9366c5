// What a head carries beyond its skin in a simulated session (sim/acquisition.h HeadExtras):
// a worn object rendered with the head, faces seen as hair, and nothing changed without them.
#include <gtest/gtest.h>

#include <algorithm>
#include <vector>

#include "sim/acquisition.h"
#include "tests/support/shapes.h"

namespace fm::sim {
namespace {

KinectParams small_camera(NoiseModel noise) {
  KinectParams k;
  k.noise = noise;
  k.intrinsics.fx = k.intrinsics.fy = 575.816 / 4.0;
  k.intrinsics.cx = 80.0;
  k.intrinsics.cy = 60.0;
  k.intrinsics.width = 160;
  k.intrinsics.height = 120;
  return k;
}

struct Scene {
  TriMesh head = test::make_icosphere(0.09, 4);
  FaceLandmarks lm{Vec3(0.03, 0.02, 0.084), Vec3(-0.03, 0.02, 0.084), Vec3(0.0, 0.0, 0.09), Vec3(0.0, -0.07, 0.055)};
  AcquisitionParams acq;
  Scene() {
    acq.frames = 3;
    acq.wall = false;
  }
};

std::vector<std::uint16_t> frame(SessionRenderer& r) {
  std::vector<std::uint16_t> raw(160 * 120);
  r.render(0, raw);
  return raw;
}

int valid(const std::vector<std::uint16_t>& raw) {
  return static_cast<int>(std::count_if(raw.begin(), raw.end(), [](std::uint16_t v) { return v != kKinectNoData; }));
}

TEST(SessionExtras, NoneChangesNothing) {
  Scene s;
  SessionRenderer plain(s.head, s.lm, s.acq, small_camera(NoiseModel::kKinect1));
  SessionRenderer empty(s.head, s.lm, s.acq, small_camera(NoiseModel::kKinect1), HeadExtras{});
  EXPECT_EQ(frame(plain), frame(empty));
}

TEST(SessionExtras, AWornObjectMovesWithTheHeadAndIsLabelledOther) {
  Scene s;
  HeadExtras e;
  e.worn = test::make_icosphere(0.015, 2);
  for (Vec3& v : e.worn.vertices) v += Vec3(0.0, 0.02, 0.13);  // in front of the face
  SessionRenderer r(s.head, s.lm, s.acq, small_camera(NoiseModel::kNone), e);
  const auto raw = frame(r);
  const auto labels = r.labels();
  const int other = static_cast<int>(std::count(labels.begin(), labels.end(), PixelLabel::kOther));
  EXPECT_GT(other, 20);  // a 3 cm ball at ~0.75 m: ~6 px across at this resolution
  // Nearer than the face: its pixels are the nearest depth of the frame.
  SessionRenderer bare(s.head, s.lm, s.acq, small_camera(NoiseModel::kNone));
  const auto raw_bare = frame(bare);
  EXPECT_LT(*std::min_element(raw.begin(), raw.end()), *std::min_element(raw_bare.begin(), raw_bare.end()));
}

TEST(SessionExtras, FacesSeenAsHairLoseDepth) {
  Scene s;
  HeadExtras e;
  e.hair_face.assign(s.head.num_faces(), 1);
  SessionRenderer hairy(s.head, s.lm, s.acq, small_camera(NoiseModel::kKinect1), e);
  SessionRenderer skin(s.head, s.lm, s.acq, small_camera(NoiseModel::kKinect1));
  // Hair drops patches (35 %) and then pixels (30 %): about half of the pixels are left.
  const int a = valid(frame(hairy)), b = valid(frame(skin));
  EXPECT_LT(a, 0.7 * b);
  EXPECT_GT(a, 0.25 * b);
  // The labels stay the skin's (kFace): the beard is part of the face.
  const auto labels = hairy.labels();
  EXPECT_EQ(std::count(labels.begin(), labels.end(), PixelLabel::kHair), 0);
}

}  // namespace
}  // namespace fm::sim
