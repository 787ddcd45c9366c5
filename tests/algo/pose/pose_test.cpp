// Head pose, pose filter and segmentation (issue 6) on simulated Kinect frames of a generator
// head (fm_sim, in memory), with the committed generic face model (data/pose/head_model.fmhm).
#include <algorithm>
#include <array>
#include <cstdio>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "algo/pose/head_tracker.h"
#include "algo/pose/pose_angles.h"
#include "algo/recon/preprocess.h"
#include "algo/recon/reconstructor.h"
#include "sim/acquisition.h"
#include "sim/foreign_head.h"
#include "sim/head_generator.h"
#include "sim/kinect_simulator.h"
#include "storage/files/face_model_file.h"

// A counting global operator new (STYLE G5): counts only while g_count_allocations is set.
namespace {
std::atomic<bool> g_count_allocations{false};
std::atomic<long> g_allocations{0};
}  // namespace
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

namespace fm::pose {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

struct World {
  FaceModel model;
  sim::GeneratedHead head;
  Eigen::Isometry3d T_cam_world;  // the protocol's sensor (0.8 m, below the face, tilted up)
};

const World& world() {
  static const World w = [] {
    World out;
    auto m = read_face_model(FM_FACE_MODEL_FILE);
    EXPECT_TRUE(m.ok());
    out.model = std::move(*m);
    out.head = sim::generate_head(sim::HeadParams{sim::Sex::kMale, 7, 0.3, 1.0});
    out.T_cam_world = sim::make_trajectory(sim::AcquisitionParams{}, out.head.landmarks).T_cam_world;
    return out;
  }();
  return w;
}

Eigen::Isometry3d head_pose(double yaw_deg, double pitch_deg, double roll_deg) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(yaw_deg * kDeg, Vec3::UnitY()) * Eigen::AngleAxisd(pitch_deg * kDeg, Vec3::UnitX()) *
                Eigen::AngleAxisd(roll_deg * kDeg, Vec3::UnitZ())).toRotationMatrix();
  return world().T_cam_world * T;
}

// A Kinect frame of the head at T_cam_head, plus an optional box (a quad facing the camera).
std::vector<std::uint16_t> render(const Eigen::Isometry3d& T_cam_head, const std::vector<Vec3>& quad_cam, std::uint64_t seed) {
  const TriMesh& mesh = world().head.mesh;
  std::vector<Vec3> v(mesh.vertices.size());
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = T_cam_head * mesh.vertices[i];
  sim::KinectSimulator sim(sim::KinectParams{});
  std::vector<std::uint16_t> raw(static_cast<std::size_t>(640 * 480));
  const std::vector<Face> quad_faces{{0, 1, 2}, {0, 2, 3}};
  std::vector<sim::SceneMesh> scene{{v, mesh.faces}};
  if (!quad_cam.empty()) scene.push_back({quad_cam, quad_faces});
  sim.render(scene, seed, raw);
  return raw;
}

HeadTrackerConfig tracker_config() {
  HeadTrackerConfig c;
  c.intrinsics = Intrinsics{};
  return c;
}

TEST(HeadPose, RecoveredWithoutPriorOnRenderedFrames) {
  // Tolerances: the sensor noise (1.5 mm at 0.8 m over ~700 model points) moves the fit by far
  // less than the generic face differs from this person (the model is the mean face); measured
  // errors are ~1-2 deg and ~5 mm, the bounds leave a margin of about 2x.
  const struct { double yaw, pitch, roll; } cases[] = {{0, 0, 0}, {35, 5, -3}, {-55, -4, 2}};
  recon::FramePyramid pyr(Intrinsics{}, recon::PreprocessParams{});
  std::uint64_t seed = 1;
  for (const auto& c : cases) {
    HeadTracker tracker(tracker_config(), world().model);
    const Eigen::Isometry3d T = head_pose(c.yaw, c.pitch, c.roll);
    pyr.load_raw(render(T, {}, seed++));
    const HeadTrackResult r = tracker.process(pyr, 1.0f / 30.0f);
    ASSERT_TRUE(r.measurement.found) << "yaw " << c.yaw;
    const PoseAngles a = pose_angles(r.measurement.T_cam_head.linear());
    const PoseAngles t = pose_angles(T.linear().cast<float>());
    EXPECT_LT(std::fabs(angle_difference(a.yaw, t.yaw)) / kDeg, 4.0) << "yaw " << c.yaw;
    EXPECT_LT(std::fabs(angle_difference(a.pitch, t.pitch)) / kDeg, 5.0) << "yaw " << c.yaw;
    EXPECT_LT(std::fabs(angle_difference(a.roll, t.roll)) / kDeg, 4.0) << "yaw " << c.yaw;
    EXPECT_LT((r.measurement.T_cam_head.translation().cast<double>() - T.translation()).norm(), 0.015) << "yaw " << c.yaw;
  }
}

TEST(HeadPose, MeasuredWithHalfTheFaceBehindAHand) {
  // While tracking (a clean frame first), a 16 x 8 cm quad 20 cm in front of the face
  // (outside the crop around the head) hides its lower half: the hidden model points leave the
  // inlier share's denominator (the sensor's uncropped depth shows the occluder), so the upper
  // half is enough for a measurement.
  const Eigen::Isometry3d T = head_pose(1, 0, 0);
  const Vec3 nose = world().head.landmarks.nose_tip;
  const double zq = nose.z() + 0.20, y0 = world().head.landmarks.chin.y() - 0.01, y1 = nose.y() + 0.005;
  const std::vector<Vec3> quad{T * Vec3(-0.08, y0, zq), T * Vec3(0.08, y0, zq), T * Vec3(0.08, y1, zq), T * Vec3(-0.08, y1, zq)};
  recon::FramePyramid pyr(Intrinsics{}, recon::PreprocessParams{});
  HeadTracker tracker(tracker_config(), world().model);
  pyr.load_raw(render(head_pose(0, 0, 0), {}, 30));
  ASSERT_TRUE(tracker.process(pyr, 1.0f / 30.0f).measurement.found);
  pyr.load_raw(render(T, quad, 31));
  const HeadTrackResult r = tracker.process(pyr, 1.0f / 30.0f);
  ASSERT_TRUE(r.measurement.found) << "share " << r.measurement.inlier_share << " hidden " << r.measurement.occluded_share;
  EXPECT_GT(r.measurement.occluded_share, 0.2f);
  const PoseAngles a = pose_angles(r.measurement.T_cam_head.linear());
  const PoseAngles t = pose_angles(T.linear().cast<float>());
  EXPECT_LT(std::fabs(angle_difference(a.yaw, t.yaw)) / kDeg, 4.0);
  EXPECT_LT(std::fabs(angle_difference(a.roll, t.roll)) / kDeg, 4.0);
  EXPECT_LT((r.measurement.T_cam_head.translation().cast<double>() - T.translation()).norm(), 0.015);
}

TEST(ProcessGuided, DoesNotFuseAHalfHiddenFace) {
  // The same hand: measured (the filter stays on track) but more than
  // max_fused_occluded_share of the face hidden, so the frame is not fused; the next clean
  // frame is.
  const Vec3 nose = world().head.landmarks.nose_tip;
  const double zq = nose.z() + 0.20, y0 = world().head.landmarks.chin.y() - 0.01, y1 = nose.y() + 0.005;
  recon::ReconstructorConfig cfg;
  cfg.volume.resolution = 110;
  cfg.volume.voxel_size_m = 0.003f;
  cfg.volume.truncation_m = 0.012f;
  recon::Reconstructor rec(cfg);
  HeadTracker tracker(tracker_config(), world().model);
  int fused_clean = 0;
  for (int f = 0; f < 4; ++f) fused_clean += process_guided(rec, tracker, render(head_pose(0.5 * f, 0, 0), {}, 40 + static_cast<std::uint64_t>(f)), 1.0f / 30.0f).recon.fused;
  EXPECT_EQ(fused_clean, 2);  // trusted from the 3rd measurement
  const Eigen::Isometry3d T = head_pose(2, 0, 0);
  const std::vector<Vec3> quad{T * Vec3(-0.08, y0, zq), T * Vec3(0.08, y0, zq), T * Vec3(0.08, y1, zq), T * Vec3(-0.08, y1, zq)};
  const GuidedFrame hidden = process_guided(rec, tracker, render(T, quad, 50), 1.0f / 30.0f);
  EXPECT_TRUE(hidden.track.measurement.found);
  EXPECT_GT(hidden.track.measurement.occluded_share, tracker.config().max_fused_occluded_share);
  EXPECT_FALSE(hidden.recon.fused);
  EXPECT_TRUE(process_guided(rec, tracker, render(head_pose(2.5, 0, 0), {}, 51), 1.0f / 30.0f).recon.fused);
}

TEST(HeadPose, NothingFoundInAnEmptyFrame) {
  recon::FramePyramid pyr(Intrinsics{}, recon::PreprocessParams{});
  std::vector<std::uint16_t> raw(640 * 480, static_cast<std::uint16_t>(std::lround(kinect_metres_to_raw(1.4))));
  pyr.load_raw(raw);
  HeadTracker tracker(tracker_config(), world().model);
  const HeadTrackResult r = tracker.process(pyr, 1.0f / 30.0f);
  EXPECT_FALSE(r.measurement.found) << "rms " << r.measurement.rms_m << " share " << r.measurement.inlier_share << " free " << r.measurement.free_space_share << " inl " << r.measurement.inliers << " t " << r.measurement.T_cam_head.translation().transpose();
  EXPECT_FALSE(r.filtered.trusted);
}

TEST(AngleConvention, RoundTripsAndSigns) {
  const PoseAngles a{0.3f, -0.2f, 0.1f};
  const PoseAngles b = pose_angles(rotation_from_angles(a));
  EXPECT_NEAR(b.yaw, a.yaw, 1e-5f);
  EXPECT_NEAR(b.pitch, a.pitch, 1e-5f);
  EXPECT_NEAR(b.roll, a.roll, 1e-5f);
  // yaw > 0: the face normal (+z head) points towards the camera's right (+x).
  const Eigen::Vector3f face_dir = rotation_from_angles(PoseAngles{0.5f, 0, 0}) * Eigen::Vector3f::UnitZ();
  EXPECT_GT(face_dir.x(), 0.0f);
  EXPECT_LT(face_dir.z(), 0.0f);
}

Pose pose_at(float x, float yaw) {
  Pose T = Pose::Identity();
  T.linear() = rotation_from_angles(PoseAngles{yaw, 0, 0});
  T.translation() = Vec3f(x, 0.0f, 0.8f);
  return T;
}

TEST(PoseFilter, GatesAnOutlierCoastsAndLoses) {
  PoseFilterParams p;
  PoseFilter f(p);
  const float dt = 1.0f / 30.0f;
  // A steady turn: 0.6 rad/s, 3 cm/s.
  for (int k = 0; k < 20; ++k) {
    const Pose z = pose_at(0.03f * dt * static_cast<float>(k), 0.6f * dt * static_cast<float>(k));
    const PoseFilterResult r = f.step(&z, dt);
    EXPECT_TRUE(r.accepted);
  }
  // An outlier 25 deg off: rejected, the prediction continues the turn.
  const Pose outlier = pose_at(0.03f * dt * 20.0f, 0.6f * dt * 20.0f + 0.44f);
  PoseFilterResult r = f.step(&outlier, dt);
  EXPECT_TRUE(r.rejected);
  EXPECT_FALSE(r.accepted);
  EXPECT_TRUE(r.trusted);  // one miss
  EXPECT_NEAR(r.angles.yaw, 0.6f * dt * 20.0f, 0.02f);
  // Coasting without measurements: untrusted after trusted_max_coast misses, lost after max_coast.
  int frame = 21;  // the outlier's frame was the first miss
  for (; frame < 20 + p.max_coast_frames; ++frame) {
    r = f.step(nullptr, dt);
    EXPECT_EQ(r.state, FilterState::kCoasting);
    EXPECT_NEAR(r.angles.yaw, 0.6f * dt * static_cast<float>(frame), 0.03f);
  }
  EXPECT_FALSE(r.trusted);
  r = f.step(nullptr, dt);
  EXPECT_EQ(r.state, FilterState::kLost);
  EXPECT_FALSE(r.trusted);
  // The next measurement restarts it.
  const Pose z = pose_at(0.0f, 0.1f);
  r = f.step(&z, dt);
  EXPECT_EQ(r.state, FilterState::kTracking);
  EXPECT_TRUE(r.accepted);
}

TEST(PoseFilter, SmoothsNoisyMeasurements) {
  PoseFilter f;
  std::mt19937 rng(3);
  std::normal_distribution<float> n_ang(0.0f, 0.03f);
  double raw_sq = 0, filt_sq = 0;
  const float dt = 1.0f / 30.0f;
  for (int k = 0; k < 90; ++k) {
    const float yaw = 0.5f * std::sin(static_cast<float>(k) * dt * 2.0f);
    const float e = n_ang(rng);
    const Pose z = pose_at(0.0f, yaw + e);
    const PoseFilterResult r = f.step(&z, dt);
    if (k < 10) continue;
    raw_sq += static_cast<double>(e * e);
    filt_sq += static_cast<double>((r.angles.yaw - yaw) * (r.angles.yaw - yaw));
  }
  EXPECT_LT(filt_sq, 0.6 * raw_sq);
}

TEST(FaceSegmenter, DropsABoxInFrontOfTheFaceAndTheShoulders) {
  const Eigen::Isometry3d T = head_pose(10, 0, 0);
  const Vec3 nose = world().head.landmarks.nose_tip, chin = world().head.landmarks.chin;
  // A 10 x 6 cm box 5 cm in front of the mouth (head frame), seen by the camera.
  const double zq = nose.z() + 0.05, yc = 0.5 * (nose.y() + chin.y());
  std::vector<Vec3> quad{T * Vec3(-0.05, yc - 0.03, zq), T * Vec3(0.05, yc - 0.03, zq), T * Vec3(0.05, yc + 0.03, zq),
                         T * Vec3(-0.05, yc + 0.03, zq)};
  recon::FramePyramid pyr(Intrinsics{}, recon::PreprocessParams{});
  pyr.load_raw(render(T, quad, 9));
  HeadTracker tracker(tracker_config(), world().model);
  const HeadTrackResult r = tracker.process(pyr, 1.0f / 30.0f);
  ASSERT_TRUE(r.measurement.found);
  ASSERT_TRUE(r.segmented);
  EXPECT_GT(r.segment.pixels, 4500);  // the model region at 0.94 m is ~8800 pixels, the box hides ~1/3
  const recon::LevelIntrinsics li = pyr.intrinsics(0);
  const Eigen::Isometry3d T_head_cam = T.inverse();
  int on_box = 0, below_neck = 0, face = 0;
  for (int v = 0; v < li.height; ++v) {
    for (int u = 0; u < li.width; ++u) {
      const std::size_t i = static_cast<std::size_t>(v * li.width + u);
      if (tracker.mask()[i] == 0) continue;
      const float z = pyr.depth_m()[i];
      if (z <= 0.0f) continue;  // a dropout inside the silhouette (kept: nothing contradicts the model)
      const Vec3 p = T_head_cam * li.backproject(u, v, z).cast<double>();
      on_box += p.z() > nose.z() + 0.03;
      // The shoulders (off the neck tube, ~6 cm radius, below its base) and the chest.
      below_neck += (p.y() < chin.y() - 0.05 && std::fabs(p.x()) > 0.085) || p.y() < chin.y() - 0.14;
      face += p.z() < nose.z() + 0.005;
    }
  }
  EXPECT_EQ(on_box, 0);
  EXPECT_EQ(below_neck, 0);
  EXPECT_GT(face, 4500);
}

TEST(FaceSegmenter, KeepsANeckLyingFartherBehindTheFaceThanTheModels) {
  // People differ in where the neck lies behind the face far more than in the face's shape:
  // this head's neck is moved back by up to 35 mm (0 at the chin, all of it from 30 mm below),
  // beyond the face's 30 mm band behind the model but within the neck's.
  const TriMesh& mesh = world().head.mesh;
  const Vec3 chin = world().head.landmarks.chin;
  const std::span<const sim::PixelLabel> region = sim::template_vertex_regions();
  ASSERT_EQ(region.size(), mesh.vertices.size());
  constexpr double kBack = 0.035;
  std::vector<Vec3> moved = mesh.vertices;
  for (std::size_t i = 0; i < moved.size(); ++i) {
    if (region[i] == sim::PixelLabel::kNeck) moved[i].z() -= kBack * std::clamp((chin.y() - moved[i].y()) / 0.03, 0.0, 1.0);
  }
  const Eigen::Isometry3d T = head_pose(0, 0, 0);
  for (Vec3& v : moved) v = T * v;
  sim::KinectSimulator kinect(sim::KinectParams{});
  std::vector<std::uint16_t> raw(static_cast<std::size_t>(640 * 480));
  kinect.render(std::vector<sim::SceneMesh>{{moved, mesh.faces}}, 5, raw);
  recon::FramePyramid pyr(Intrinsics{}, recon::PreprocessParams{});
  pyr.load_raw(raw);
  HeadTracker tracker(tracker_config(), world().model);
  const HeadTrackResult r = tracker.process(pyr, 1.0f / 30.0f);
  ASSERT_TRUE(r.measurement.found);  // the pose fit uses the face only
  // The front of the moved neck: 35-90 mm below the chin, within 30 mm of the midline.
  const recon::LevelIntrinsics li = pyr.intrinsics(0);
  const Eigen::Isometry3d T_head_cam = T.inverse();
  auto neck_recall = [&](const SegmentParams& sp) {
    FaceSegmenter seg(Intrinsics{}, world().model, sp);
    (void)seg.segment(pyr.depth_m(), r.measurement.T_cam_head, r.measurement.scale, r.measurement.shape, true);
    int neck = 0, kept = 0;
    for (int v = 0; v < li.height; ++v) {
      for (int u = 0; u < li.width; ++u) {
        const std::size_t i = static_cast<std::size_t>(v * li.width + u);
        const float z = pyr.depth_m()[i];
        if (z <= 0.0f) continue;
        const Vec3 p = T_head_cam * li.backproject(u, v, z).cast<double>();
        if (p.y() > chin.y() - 0.035 || p.y() < chin.y() - 0.09 || std::fabs(p.x()) > 0.03 || p.z() < chin.z() - 0.15) continue;
        ++neck;
        kept += seg.mask()[i] != 0;
      }
    }
    EXPECT_GT(neck, 300);
    return neck > 0 ? static_cast<double>(kept) / neck : 0.0;
  };
  SegmentParams face_band;  // the neck held to the face's band
  face_band.neck_band_back_m = face_band.band_back_m;
  const double with_face_band = neck_recall(face_band), with_neck_band = neck_recall(SegmentParams{});
  std::printf("front of the neck kept: %.3f with the face's band, %.3f with the neck's\n", with_face_band, with_neck_band);
  EXPECT_LT(with_face_band, 0.5);
  EXPECT_GT(with_neck_band, 0.95);
}

TEST(FaceSegmenter, KeepsDropoutsInsideTheSilhouetteOnlyWhenMeasured) {
  // A 6 x 6 pixel hole (no depth) in the cheek: inside the silhouette, so part of the face when
  // the pose was measured in this frame; with keep_dropouts false (a coasting frame) it is not.
  const Eigen::Isometry3d T = head_pose(10, 0, 0);
  std::vector<std::uint16_t> raw = render(T, {}, 21);
  const Vec3 cheek = T * (world().head.landmarks.nose_tip + Vec3(0.035, -0.01, -0.03));
  const Intrinsics intr{};
  const int uc = static_cast<int>(std::lround(intr.fx * cheek.x() / cheek.z() + intr.cx));
  const int vc = static_cast<int>(std::lround(intr.fy * cheek.y() / cheek.z() + intr.cy));
  for (int v = vc - 3; v < vc + 3; ++v) {
    for (int u = uc - 3; u < uc + 3; ++u) raw[static_cast<std::size_t>(v * 640 + u)] = kKinectNoData;
  }
  recon::FramePyramid pyr(intr, recon::PreprocessParams{});
  pyr.load_raw(raw);
  HeadTracker tracker(tracker_config(), world().model);
  const HeadTrackResult r = tracker.process(pyr, 1.0f / 30.0f);
  ASSERT_TRUE(r.measurement.found);
  ASSERT_TRUE(r.filtered.accepted);
  auto hole_kept = [&](std::span<const std::uint8_t> mask) {
    int n = 0;
    for (int v = vc - 3; v < vc + 3; ++v) {
      for (int u = uc - 3; u < uc + 3; ++u) n += mask[static_cast<std::size_t>(v * 640 + u)] != 0;
    }
    return n;
  };
  EXPECT_EQ(hole_kept(tracker.mask()), 36);
  FaceSegmenter seg(intr, world().model);
  (void)seg.segment(pyr.depth_m(), r.measurement.T_cam_head, r.measurement.scale, r.measurement.shape, false);
  EXPECT_EQ(hole_kept(seg.mask()), 0);
}

TEST(FaceSegmenter, SegmentsFaceAndNeckInARoomWhileTheHeadTurns) {
  // The figures (precision >= 0.98, recall >= 0.95 of face + neck against the
  // simulator's labels) over the first half of a +-40 deg turn in a room (hair cap, chair,
  // second person, wall): the person's shape (modes), the neck's twist towards the shoulders
  // and the dropouts inside the silhouette all count here.
  sim::AcquisitionParams acq;
  acq.frames = 60;  // the turn's peak at frame 15 (the protocol's speed x 2.5)
  acq.seed = 3;
  acq.clutter.hair = acq.clutter.chair = acq.clutter.second_person = true;
  sim::SessionRenderer renderer(world().head.mesh, world().head.landmarks, acq, sim::KinectParams{});
  recon::FramePyramid pyr(Intrinsics{}, recon::PreprocessParams{});
  HeadTracker tracker(tracker_config(), world().model);
  std::vector<std::uint16_t> raw(640 * 480);
  long long tp = 0, fp = 0, fn = 0, strip = 0, strip_on_head = 0;
  for (int f = 0; f < 16; ++f) {
    renderer.render(f, raw);
    pyr.load_raw(raw);
    const HeadTrackResult r = tracker.process(pyr, 1.0f / 30.0f);
    ASSERT_TRUE(r.measurement.found) << f;
    const std::span<const sim::PixelLabel> labels = renderer.labels();
    for (std::size_t i = 0; i < labels.size(); ++i) {
      const bool truth = labels[i] == sim::PixelLabel::kFace || labels[i] == sim::PixelLabel::kNeck;
      if (tracker.mask()[i] == FaceSegmenter::kMaskScalp) {  // the scalp's strip (fused, not tracked): not face + neck by design
        ++strip;
        strip_on_head += truth || labels[i] == sim::PixelLabel::kHair;
        continue;
      }
      const bool m = tracker.mask()[i] != 0;
      tp += truth && m;
      fp += !truth && m;
      fn += truth && !m;
    }
  }
  const double precision = static_cast<double>(tp) / static_cast<double>(tp + fp);
  const double recall = static_cast<double>(tp) / static_cast<double>(tp + fn);
  std::printf("segmentation over 16 frames: precision %.4f, recall %.4f; the scalp's strip %lld pixels, %.4f of them on the head\n",
              precision, recall, strip, strip > 0 ? static_cast<double>(strip_on_head) / static_cast<double>(strip) : 0.0);
  EXPECT_GE(precision, 0.98);
  EXPECT_GE(recall, 0.95);
  // The strip lies on the head (hair, or face and neck at its edge) as the mask's precision does.
  ASSERT_GT(strip, 0);
  EXPECT_GE(static_cast<double>(strip_on_head) / static_cast<double>(strip), 0.98);
}

// A head our generator never made, wearing glasses (sim/foreign_head: 3.2 mm rims 14 mm in front
// of the eyes, at least 4 mm off the skin, a bridge, temples to the ears), over the first half
// of the +-40 deg turn, three ways: as the tree was before issue 14's glasses work (neither
// rule), with the pose fit's near-occluder rule only, and with the segmenter's eye band too
// (the defaults). The rule keeps the fit on the face (without it the rims pull the fit off and
// the pose is lost); the eye band takes the rims around the eyes out of the mask while the
// skin there stays. The rims are the frame's pixels within 20 mm (across the face) of an eye
// landmark: the rims' ellipses are 46 x 32 mm about the eyes; the frame over the brows, where
// it lies 4-6 mm off the skin (inside the 6 mm band), the bridge and the temples stay by design.
TEST(FaceSegmenter, DropsAGlassesFrameAroundTheEyesOfAForeignHead) {
  std::uint32_t seed = 1;
  while (!sim::draw_foreign_identity(seed, true).glasses || sim::draw_foreign_identity(seed, true).beard != sim::Beard::kNone) ++seed;
  sim::ForeignHeadParams fp;
  fp.seed = seed;
  fp.male = true;
  const sim::ForeignHead head = sim::generate_foreign_head(fp);
  ASSERT_FALSE(head.glasses.faces.empty());
  sim::AcquisitionParams acq;
  acq.frames = 60;
  acq.seed = 5;
  sim::SessionRenderer renderer(head.mesh, head.landmarks, acq, sim::KinectParams{}, sim::HeadExtras{head.glasses, {}});
  struct Run {
    double rims_kept = 0.0, eyes_kept = 0.0, yaw_err_deg = 0.0;
  };
  auto run = [&](bool near_occluder, bool eye_band) {
    HeadTrackerConfig cfg = tracker_config();
    if (!near_occluder) {
      cfg.pose.near_occluder_m = 0.0f;
      cfg.segment.band_front_m = 0.015f;  // the band before the rule
    }
    if (!eye_band) cfg.segment.eye_band_front_m = 0.0f;
    recon::FramePyramid pyr(Intrinsics{}, recon::PreprocessParams{});
    HeadTracker tracker(cfg, world().model);
    std::vector<std::uint16_t> raw(640 * 480);
    long long rims = 0, rims_kept = 0, eyes = 0, eyes_kept = 0;
    std::vector<double> yaw_err;
    const recon::LevelIntrinsics li = pyr.intrinsics(0);
    const std::array<Vec3, 2> eye{head.landmarks.left_eye, head.landmarks.right_eye};
    for (int f = 0; f < 16; ++f) {
      renderer.render(f, raw);
      pyr.load_raw(raw);
      const HeadTrackResult r = tracker.process(pyr, 1.0f / 30.0f);
      const Eigen::Isometry3d T = renderer.trajectory().T_cam_head(static_cast<std::size_t>(f));
      const float truth = pose_angles(T.linear().cast<float>()).yaw;
      yaw_err.push_back(r.measurement.found ? std::fabs(angle_difference(pose_angles(r.measurement.T_cam_head.linear()).yaw, truth)) / kDeg : 180.0);
      if (!r.segmented) continue;
      const Eigen::Isometry3d T_head_cam = T.inverse();
      const std::span<const sim::PixelLabel> labels = renderer.labels();
      for (int v = 0; v < li.height; ++v) {
        for (int u = 0; u < li.width; ++u) {
          const std::size_t i = static_cast<std::size_t>(v * li.width + u);
          const float z = pyr.depth_m()[i];
          if (z <= 0.0f) continue;
          const bool kept = tracker.mask()[i] != 0;
          const Vec3 p = T_head_cam * li.backproject(u, v, z).cast<double>();
          for (const Vec3& e : eye) {
            if (labels[i] == sim::PixelLabel::kOther && (p - e).head<2>().norm() < 0.020) {
              ++rims;
              rims_kept += kept;
            } else if (labels[i] == sim::PixelLabel::kFace && (p - e).norm() < 0.012) {
              ++eyes;
              eyes_kept += kept;
            }
          }
        }
      }
    }
    std::sort(yaw_err.begin(), yaw_err.end());
    return Run{rims > 0 ? static_cast<double>(rims_kept) / static_cast<double>(rims) : 0.0,
               eyes > 0 ? static_cast<double>(eyes_kept) / static_cast<double>(eyes) : 0.0, yaw_err[yaw_err.size() / 2]};
  };
  const Run neither = run(false, false), rule = run(true, false), both = run(true, true);
  std::printf("foreign seed %u with glasses, 16 frames (neither / near-occluder rule / and the eye band): median yaw error %.1f / %.1f / %.1f deg, "
              "rims around the eyes kept %.3f / %.3f / %.3f, skin within 12 mm of the eyes kept %.3f / %.3f / %.3f\n",
              seed, neither.yaw_err_deg, rule.yaw_err_deg, both.yaw_err_deg, neither.rims_kept, rule.rims_kept, both.rims_kept,
              neither.eyes_kept, rule.eyes_kept, both.eyes_kept);
  EXPECT_LT(both.yaw_err_deg, 4.0);     // as on our own heads (HeadPose.RecoveredWithoutPriorOnRenderedFrames)
  EXPECT_GT(neither.yaw_err_deg, 4.0);  // the rims pull the fit off: lost in most frames
  EXPECT_LT(both.rims_kept, rule.rims_kept);
  EXPECT_GT(both.eyes_kept, 0.9);
}

TEST(HeadTracker, NoAllocationPerFrame) {
  recon::FramePyramid pyr(Intrinsics{}, recon::PreprocessParams{});
  const auto f0 = render(head_pose(0, 0, 0), {}, 11), f1 = render(head_pose(2, 0, 0), {}, 12);
  std::vector<std::uint16_t> empty(640 * 480, kKinectNoData);
  HeadTracker tracker(tracker_config(), world().model);
  pyr.load_raw(f0);
  (void)tracker.process(pyr, 1.0f / 30.0f);  // warm-up
  g_allocations = 0;
  g_count_allocations = true;
  pyr.load_raw(f1);
  const HeadTrackResult a = tracker.process(pyr, 1.0f / 30.0f);  // from the prior
  pyr.load_raw(empty);
  (void)tracker.process(pyr, 1.0f / 30.0f);  // coasting
  tracker.reset();
  pyr.load_raw(f0);
  const HeadTrackResult c = tracker.process(pyr, 1.0f / 30.0f);  // hypotheses
  g_count_allocations = false;
  EXPECT_EQ(g_allocations.load(), 0);
  EXPECT_TRUE(a.measurement.found);
  EXPECT_TRUE(c.measurement.found);
}

TEST(ProcessGuided, DrivesTheReconstructor) {
  // A short turn (10 frames, +-8 deg) behind an empty frame: the stage keeps the empty frame
  // and the untrusted first frames out of the volume, then fuses every frame, tracked.
  sim::AcquisitionParams acq;
  acq.frames = 10;
  acq.yaw_deg = 8.0;
  acq.seed = 4;
  sim::SessionRenderer renderer(world().head.mesh, world().head.landmarks, acq, sim::KinectParams{});
  recon::ReconstructorConfig cfg;
  cfg.volume.resolution = 110;
  cfg.volume.voxel_size_m = 0.003f;
  cfg.volume.truncation_m = 0.012f;
  recon::Reconstructor rec(cfg);
  HeadTracker tracker(tracker_config(), world().model);
  std::vector<std::uint16_t> raw(640 * 480, kKinectNoData);
  EXPECT_FALSE(process_guided(rec, tracker, raw, 1.0f / 30.0f).recon.head_found);
  int fused = 0;
  for (int f = 0; f < renderer.num_frames(); ++f) {
    renderer.render(f, raw);
    const recon::FrameResult r = process_guided(rec, tracker, raw, 1.0f / 30.0f).recon;
    EXPECT_TRUE(r.head_found) << f;
    if (f >= 2) {
      EXPECT_NE(r.quality, recon::TrackQuality::kLost) << f;  // trusted from the 3rd measurement
    }
    fused += r.fused;
  }
  EXPECT_EQ(fused, renderer.num_frames() - 2);
  // The volume sits at the head centre of the first fused frame.
  const Eigen::Isometry3d T0 = renderer.trajectory().T_cam_head(2);
  EXPECT_LT((rec.volume().centre().cast<double>() - T0.translation()).norm(), 0.015);
}

}  // namespace
}  // namespace fm::pose
