// Counts global operator new calls to check that SessionRenderer::render allocates nothing,
// clutter included (STYLE G5). Skipped under AddressSanitizer, which owns new.
#include <atomic>
#include <cstdlib>
#include <new>
#include <vector>

#include <gtest/gtest.h>

#include "sim/acquisition.h"
#include "sim/head_generator.h"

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

namespace fm::sim {
namespace {

TEST(SessionRenderer, RoomFramesAllocateNothing) {
#if !FM_COUNT_NEW
  GTEST_SKIP() << "operator new is owned by AddressSanitizer";
#else
  const GeneratedHead head = generate_head({Sex::kMale, 7, 0.5, 1.0});
  AcquisitionParams acq;
  acq.frames = 4;
  acq.wall_behind_m = 2.0;
  acq.clutter.hair = acq.clutter.chair = acq.clutter.second_person = true;
  acq.clutter.hand_first = 2;
  acq.clutter.hand_last = 3;
  acq.clutter.empty_frames = 1;
  KinectParams k;
  k.intrinsics.fx = k.intrinsics.fy = 575.816 / 4.0;
  k.intrinsics.cx = 80.0;
  k.intrinsics.cy = 60.0;
  k.intrinsics.width = 160;
  k.intrinsics.height = 120;
  const long start = g_news.load();
  SessionRenderer r(head.mesh, head.landmarks, acq, k);
  std::vector<std::uint16_t> raw(160 * 120);
  const long before = g_news.load();
  EXPECT_GT(before - start, 0);  // the counter works: construction allocates
  for (int i = 0; i < r.num_frames(); ++i) r.render(i, raw);
  EXPECT_EQ(g_news.load() - before, 0);
#endif
}

}  // namespace
}  // namespace fm::sim
