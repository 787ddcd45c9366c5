// Ground-truth labels and clutter of simulated sessions (sim/acquisition.h, issue 6 point 5).
// Small images (160 x 120) and few frames: the suite also runs under qemu-aarch64.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <vector>

#include "sim/acquisition.h"
#include "sim/head_generator.h"

namespace fm::sim {
namespace {

const GeneratedHead& head() {
  static const GeneratedHead h = generate_head({Sex::kFemale, 3, 0.0, 1.0});
  return h;
}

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

std::array<int, kNumPixelLabels> histogram(std::span<const PixelLabel> labels) {
  std::array<int, kNumPixelLabels> h{};
  for (const PixelLabel l : labels) ++h[static_cast<std::size_t>(l)];
  return h;
}

int count(std::span<const PixelLabel> labels, PixelLabel l) { return histogram(labels)[static_cast<std::size_t>(l)]; }

bool is_person(PixelLabel l) {
  return l == PixelLabel::kFace || l == PixelLabel::kNeck || l == PixelLabel::kHair || l == PixelLabel::kTorso;
}

struct Frame {
  std::vector<std::uint16_t> raw;
  std::vector<PixelLabel> labels;
};

Frame render(SessionRenderer& r, int frame) {
  Frame f;
  f.raw.resize(static_cast<std::size_t>(r.simulator().params().intrinsics.width * r.simulator().params().intrinsics.height));
  r.render(frame, f.raw);
  f.labels.assign(r.labels().begin(), r.labels().end());
  return f;
}

std::uint64_t fnv1a(std::span<const std::uint16_t> raw) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (const std::uint16_t v : raw) {
    for (const int shift : {0, 8}) {
      h ^= static_cast<std::uint8_t>(v >> shift);
      h *= 0x100000001b3ull;
    }
  }
  return h;
}

// The default session renders the bytes it rendered before labels and clutter existed: the hash
// is that of frame 1 of `facemorph simulate --frames 4 --seed 5 --head H.ply --landmarks L.json`
// built from the commit before them (87d93c7), H and L this suite's head (subject seed 3, fat 0)
// as `facemorph head` writes it today (issue 14 widened the generator's identities, which changed
// that head; the old hash, of the old head, was 0x3c26034ce2e25a7b).
TEST(SessionClutter, DefaultSessionIsUnchanged) {
  AcquisitionParams acq;
  acq.frames = 4;
  acq.seed = 5;
  SessionRenderer r(head().mesh, head().landmarks, acq, KinectParams{});
  std::vector<std::uint16_t> raw(640 * 480);
  r.render(1, raw);
  EXPECT_EQ(fnv1a(raw), 0xb5e3c20d5e5aa492ull);
}

TEST(SessionClutter, LabelsAgreeWithTheIdealDepth) {
  AcquisitionParams acq;
  acq.frames = 2;
  SessionRenderer r(head().mesh, head().landmarks, acq, small_camera(NoiseModel::kNone));
  const Frame f = render(r, 0);
  const DepthRenderer& ideal = r.simulator().ideal();
  for (int v = 0; v < ideal.height(); ++v) {
    for (int u = 0; u < ideal.width(); ++u) {
      const PixelLabel l = ideal.label(u, v);
      if (ideal.depth(u, v) == DepthRenderer::kEmpty) {
        ASSERT_EQ(l, PixelLabel::kBackground) << u << "," << v;
      }
      if (is_person(l)) {
        ASSERT_EQ(ideal.object(u, v), 0) << u << "," << v;  // the head mesh
      }
      if (ideal.object(u, v) == 1) {
        ASSERT_EQ(l, PixelLabel::kBackground);  // the wall
      }
    }
  }
  const auto h = histogram(f.labels);
  std::printf("labels, 160x120 clean: bg %d face %d neck %d hair %d torso %d other %d\n", h[0], h[1], h[2], h[3], h[4],
              h[5]);
  EXPECT_GT(h[1], 400);  // the face fills much of the view at 0.8 m
  EXPECT_GT(h[2], 50);
  EXPECT_GT(h[3], 50);
  EXPECT_GT(h[4], 50);
  EXPECT_EQ(h[5], 0);
  // The face is where the nose tip projects.
  const Vec3 nose = r.trajectory().T_cam_head(0) * head().landmarks.nose_tip;
  const Vec2 uv = r.simulator().params().intrinsics.project(nose);
  EXPECT_EQ(ideal.label(static_cast<int>(uv.x() + 0.5), static_cast<int>(uv.y() + 0.5)), PixelLabel::kFace);
}

TEST(SessionClutter, HandOccludesTheFaceInItsFrames) {
  AcquisitionParams acq;
  acq.frames = 3;
  acq.clutter.hand_first = 1;
  acq.clutter.hand_last = 1;
  SessionRenderer with(head().mesh, head().landmarks, acq, small_camera(NoiseModel::kNone));
  acq.clutter.hand_first = acq.clutter.hand_last = -1;
  SessionRenderer without(head().mesh, head().landmarks, acq, small_camera(NoiseModel::kNone));
  EXPECT_EQ(count(render(with, 0).labels, PixelLabel::kOther), 0);
  const Frame a = render(without, 1);
  const Frame b = render(with, 1);
  const int hand = count(b.labels, PixelLabel::kOther);
  std::printf("hand: %d pixels; face %d -> %d\n", hand, count(a.labels, PixelLabel::kFace), count(b.labels, PixelLabel::kFace));
  EXPECT_GT(hand, 300);
  EXPECT_LT(count(b.labels, PixelLabel::kFace), count(a.labels, PixelLabel::kFace) - 200);
  int in_front = 0, over_face = 0;
  for (std::size_t i = 0; i < a.labels.size(); ++i) {
    if (b.labels[i] != PixelLabel::kOther || a.labels[i] != PixelLabel::kFace) continue;
    ++over_face;
    // Nearer than the face by 0.15-0.3 m.
    const double dz = kinect_raw_to_metres(a.raw[i]) - kinect_raw_to_metres(b.raw[i]);
    if (dz > 0.1 && dz < 0.35) ++in_front;
  }
  EXPECT_GT(over_face, 200);
  EXPECT_EQ(in_front, over_face);
}

TEST(SessionClutter, EmptyFramesShowNobody) {
  AcquisitionParams acq;
  acq.frames = 3;
  acq.clutter.empty_frames = 1;
  SessionRenderer r(head().mesh, head().landmarks, acq, small_camera(NoiseModel::kNone));
  const Frame empty = render(r, 0), full = render(r, 1);
  for (const PixelLabel l : empty.labels) ASSERT_FALSE(is_person(l));
  EXPECT_GT(count(full.labels, PixelLabel::kFace), 400);
  EXPECT_TRUE(r.trajectory().T_world_head[0].isApprox(r.trajectory().T_world_head[1], 0.0));
}

TEST(SessionClutter, FasterTurnAdvancesThePhase) {
  AcquisitionParams slow, fast;
  slow.frames = fast.frames = 40;
  fast.turn_speed = 2.0;
  const Trajectory a = make_trajectory(slow, head().landmarks), b = make_trajectory(fast, head().landmarks);
  for (std::size_t i = 0; i < 20; ++i) EXPECT_TRUE(b.T_world_head[i].isApprox(a.T_world_head[2 * i], 1e-12)) << i;
}

// The room: hair cap, chair, second person, hand; deterministic, the hair seen poorly.
TEST(SessionClutter, RoomIsDeterministicAndHairDropsOut) {
  AcquisitionParams acq;
  acq.frames = 3;
  acq.wall_behind_m = 2.0;
  acq.clutter.hair = acq.clutter.chair = acq.clutter.second_person = true;
  acq.clutter.hand_first = acq.clutter.hand_last = 2;
  SessionRenderer r1(head().mesh, head().landmarks, acq, small_camera(NoiseModel::kKinect1));
  SessionRenderer r2(head().mesh, head().landmarks, acq, small_camera(NoiseModel::kKinect1));
  EXPECT_FALSE(r1.hair_faces().empty());
  for (const int frame : {1, 2}) {
    const Frame a = render(r1, frame), b = render(r2, frame);
    EXPECT_EQ(a.raw, b.raw);
    EXPECT_EQ(a.labels, b.labels);
  }
  const Frame f = render(r1, 1);
  const auto h = histogram(f.labels);
  std::printf("labels, 160x120 room: bg %d face %d neck %d hair %d torso %d other %d\n", h[0], h[1], h[2], h[3], h[4],
              h[5]);
  EXPECT_GT(h[5], 200);  // chair and second person
  int hair = 0, hair_lost = 0, face = 0, face_lost = 0;
  for (std::size_t i = 0; i < f.labels.size(); ++i) {
    const bool lost = f.raw[i] == kKinectNoData;
    if (f.labels[i] == PixelLabel::kHair) {
      ++hair;
      hair_lost += lost ? 1 : 0;
    } else if (f.labels[i] == PixelLabel::kFace) {
      ++face;
      face_lost += lost ? 1 : 0;
    }
  }
  std::printf("no data: hair %d of %d, face %d of %d\n", hair_lost, hair, face_lost, face);
  EXPECT_GT(hair_lost, hair * 4 / 10);
  EXPECT_LT(face_lost, face * 2 / 10);
}

}  // namespace
}  // namespace fm::sim
