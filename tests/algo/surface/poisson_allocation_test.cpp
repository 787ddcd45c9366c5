// Counts global operator new calls to check the "no allocation after warm-up" contract of
// PoissonReconstructor::reconstruct (STYLE G5). Skipped under AddressSanitizer, which owns new.
#include <atomic>
#include <cstdlib>
#include <new>
#include <vector>

#include <gtest/gtest.h>

#include "algo/surface/poisson_reconstructor.h"
#include "tests/support/shapes.h"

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

namespace fm {
namespace {

TEST(PoissonReconstructor, NoAllocationAfterFirstCall) {
#if !FM_COUNT_NEW
  GTEST_SKIP() << "operator new is owned by AddressSanitizer";
#else
  const TriMesh sphere = test::make_icosphere(0.08, 5);  // 10242 vertices = oriented samples
  std::vector<Vec3> normals;
  for (const Vec3& v : sphere.vertices) normals.push_back(v.normalized());
  PoissonConfig cfg;
  cfg.max_resolution = 32;
  cfg.levels = 3;
  cfg.max_points = sphere.num_vertices();
  PoissonReconstructor rec(cfg);
  TriMesh out;
  const long start = g_news.load();
  ASSERT_TRUE(rec.reconstruct(sphere.vertices, normals, {}, out).ok());
  EXPECT_GT(g_news.load() - start, 0);  // the counter works: the first call grows `out`
  const long before = g_news.load();
  const bool ok = rec.reconstruct(sphere.vertices, normals, {}, out).ok();
  const long after = g_news.load();
  ASSERT_TRUE(ok);
  EXPECT_EQ(after - before, 0);
#endif
}

}  // namespace
}  // namespace fm
