// The shared scan pipeline (scan/scan_session.h): no allocation per frame, a session reused for
// the next scan gives the same bytes as a fresh one, millimetre frames (OpenNI2) reconstruct
// the surface the disparity frames (libfreenect) do, and the frame bookkeeping the daemon's
// capture rule relies on.
#include "scan/scan_session.h"

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>
#include <vector>

#include <gtest/gtest.h>

#include "algo/surface/compare_surfaces.h"
#include "scan/scan_trust.h"
#include "sim/acquisition.h"
#include "sim/head_generator.h"
#include "sim/kinect_simulator.h"
#include "storage/files/face_model_file.h"

#if defined(__SANITIZE_ADDRESS__)
#define FM_COUNT_NEW 0
#else
#define FM_COUNT_NEW 1
#endif

#if FM_COUNT_NEW
namespace {
std::atomic<long> g_news{0};
}  // namespace
void* operator new(std::size_t n) {
  g_news.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
#endif

namespace fm::scan {
namespace {

struct Recording {
  std::vector<std::vector<std::uint16_t>> frames;
  std::vector<double> time_s;
  Intrinsics intrinsics;
};

// The first 16 frames (0.5 s) of a generated head's +-40 deg protocol, the simulated Kinect v1, noise on.
const Recording& recording() {
  static const Recording rec = [] {
    const sim::GeneratedHead head = sim::generate_head({sim::Sex::kFemale, 11, 0.4, 1.0});
    sim::AcquisitionParams acq;
    acq.frames = 150;  // the protocol's timing; only its first frames are rendered
    acq.seed = 5;
    sim::KinectParams k;
    sim::SessionRenderer r(head.mesh, head.landmarks, acq, k);
    Recording out;
    out.intrinsics = k.intrinsics;
    for (int i = 0; i < 16; i += 1) {
      out.frames.emplace_back(static_cast<std::size_t>(k.intrinsics.width * k.intrinsics.height));
      r.render(i, out.frames.back());
      out.time_s.push_back(r.trajectory().time_s[static_cast<std::size_t>(i)]);
    }
    return out;
  }();
  return rec;
}

const pose::FaceModel& face_model() {
  static const pose::FaceModel m = *read_face_model(FM_FACE_MODEL_FILE);
  return m;
}

ScanConfig config(HeadFinder finder, DepthEncoding enc = DepthEncoding::kKinectDisparity11) {
  ScanConfig c;
  c.intrinsics = recording().intrinsics;
  c.encoding = enc;
  c.head_finder = finder;
  c.max_frames = 64;
  c.poisson.max_resolution = 64;  // a coarser surface is enough to compare; 8x less work (qemu)
  return c;
}

void push_all(ScanSession& s, const std::vector<std::vector<std::uint16_t>>& frames) {
  s.start();
  for (std::size_t i = 0; i < frames.size(); ++i) (void)s.push(frames[i], recording().time_s[i]);
}

TEST(ScanSession, PushAllocatesNothing) {
#if !FM_COUNT_NEW
  GTEST_SKIP() << "operator new is owned by AddressSanitizer";
#else
  for (const HeadFinder finder : {HeadFinder::kPose, HeadFinder::kRoi}) {
    ScanSession s(config(finder), ScanModels{nullptr, &face_model()});
    s.start();
    const long before = g_news.load();
    for (std::size_t i = 0; i < 6; ++i) (void)s.push(recording().frames[i], recording().time_s[i]);
    EXPECT_EQ(g_news.load() - before, 0) << "finder " << static_cast<int>(finder);
    EXPECT_GT(s.frames_fused(), 0);  // the frames did go through the whole core
  }
#endif
}

TEST(ScanSession, AReusedSessionGivesTheBytesOfAFreshOne) {
  ScanSession reused(config(HeadFinder::kPose), ScanModels{nullptr, &face_model()});
  // A first scan of other frames (reversed) leaves state behind if start() misses any.
  std::vector<std::vector<std::uint16_t>> reversed(recording().frames.rbegin(), recording().frames.rend());
  push_all(reused, reversed);
  ASSERT_TRUE(reused.build_surface().ok());
  push_all(reused, recording().frames);
  ASSERT_TRUE(reused.build_surface().ok());
  ScanSession fresh(config(HeadFinder::kPose), ScanModels{nullptr, &face_model()});
  push_all(fresh, recording().frames);
  ASSERT_TRUE(fresh.build_surface().ok());
  ASSERT_EQ(reused.mesh().num_vertices(), fresh.mesh().num_vertices());
  ASSERT_EQ(reused.mesh().num_faces(), fresh.mesh().num_faces());
  for (std::size_t i = 0; i < fresh.mesh().num_vertices(); ++i) {
    ASSERT_EQ(reused.mesh().vertices[i], fresh.mesh().vertices[i]) << "vertex " << i;
  }
  EXPECT_EQ(reused.frame_summary().fused, fresh.frame_summary().fused);
}

// The same frames in millimetres (as OpenNI2 gives them): each sample moves by at most 0.5 mm
// (the rounding), so the fused surface cannot move by more on average; tracking the same frames
// may differ a little, which the p95 bound leaves room for.
TEST(ScanSession, MillimetreFramesReconstructTheSurfaceOfDisparityFrames) {
  std::vector<std::vector<std::uint16_t>> mm = recording().frames;
  for (auto& f : mm) {
    for (auto& v : f) v = static_cast<std::uint16_t>(std::lround(kinect_raw_to_metres(v) * 1000.0));
  }
  ScanSession disparity(config(HeadFinder::kPose), ScanModels{nullptr, &face_model()});
  push_all(disparity, recording().frames);
  ASSERT_TRUE(disparity.build_surface().ok());
  ScanSession millimetres(config(HeadFinder::kPose, DepthEncoding::kMillimetres), ScanModels{nullptr, &face_model()});
  push_all(millimetres, mm);
  ASSERT_TRUE(millimetres.build_surface().ok());
  EXPECT_EQ(millimetres.frame_summary().fused, disparity.frame_summary().fused);
  const TriMesh& ref = disparity.mesh();
  Vec3 front = ref.vertices[0];
  for (const Vec3& v : ref.vertices) {
    if (v.z() > front.z()) front = v;  // the nose tip: the most anterior point (+z out of the face)
  }
  auto cmp = compare_surfaces(millimetres.mesh(), ref, front, 0.09);
  ASSERT_TRUE(cmp.ok()) << cmp.error().message;
  EXPECT_LT(cmp->distance.mean, 0.0005);
  EXPECT_LT(cmp->distance.p95, 0.0010);
  EXPECT_GT(cmp->completeness, 0.97);
}

TEST(ScanSession, CountsFramesFromTheFirstFusedAndIgnoresFramesBeyondItsSize) {
  ScanConfig c = config(HeadFinder::kRoi);
  c.max_frames = 3;
  ScanSession s(c, ScanModels{});
  s.start();
  EXPECT_EQ(s.frames_since_first_fused(), 0);
  std::vector<std::uint16_t> empty(recording().frames[0].size(), kKinectNoData);
  EXPECT_FALSE(s.push(empty, 0.0).head_found);
  EXPECT_EQ(s.frames_since_first_fused(), 0);
  EXPECT_TRUE(s.push(recording().frames[0], 0.033).fused);
  EXPECT_TRUE(s.push(recording().frames[1], 0.066).head_found);  // counted whether or not it is fused
  EXPECT_EQ(s.frames_since_first_fused(), 2);
  EXPECT_EQ(s.push(recording().frames[2], 0.1).index, -1);  // the session holds 3 frames
  EXPECT_EQ(s.frames_pushed(), 3);
  const FrameSummary f = s.frame_summary();
  EXPECT_EQ(f.total, 3);
  EXPECT_EQ(f.without_head, 1);
  EXPECT_EQ(f.frames_with_head_span, 2);
  EXPECT_EQ(s.world_frame(), 1);
  s.start();
  EXPECT_EQ(s.frames_pushed(), 0);
  EXPECT_EQ(s.world_frame(), -1);
}

TEST(ScanSession, NothingFusedIsAClearError) {
  ScanSession s(config(HeadFinder::kRoi), ScanModels{});
  s.start();
  std::vector<std::uint16_t> empty(recording().frames[0].size(), kKinectNoData);
  (void)s.push(empty, 0.0);
  auto r = s.build_surface();
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kNumerical);
  EXPECT_EQ(r.error().message, "no head in view in any of the 1 frames");
}

TEST(ScanTrust, TooFewFusedFramesIsADoubt) {
  EXPECT_EQ(fused_doubt(75, 150), "");
  EXPECT_EQ(fused_doubt(74, 150), "only 74 of 150 frames were fused");
  TrustLimits strict;
  strict.min_fused_share = 0.9;
  EXPECT_EQ(fused_doubt(134, 150, strict), "only 134 of 150 frames were fused");
}

}  // namespace
}  // namespace fm::scan
