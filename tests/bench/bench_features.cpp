// The four measurements on the ~60 000-vertex procedural head (issue: < 50 ms with exact
// geodesics, < 20 ms with Dijkstra, one core). Run: make bench.
#include <benchmark/benchmark.h>

#include "algo/features/face_measurements.h"
#include "algo/features/sphere_section.h"
#include "sim/simple_head.h"

namespace {

const fm::sim::SimpleHead& head() {
  static const fm::sim::SimpleHead h = fm::sim::make_simple_head();
  return h;
}

void measure_all(benchmark::State& state, fm::GeodesicMethod method) {
  fm::FaceMeasurer measurer(head().mesh);
  fm::MeasurementParams p;
  p.geodesic = method;
  for (auto _ : state) {
    auto m = measurer.measure(head().landmarks, p);
    if (!m) state.SkipWithError(m.error().message.c_str());
    benchmark::DoNotOptimize(m);
  }
  state.counters["vertices"] = static_cast<double>(head().mesh.num_vertices());
}

void BM_AllFour_Exact(benchmark::State& s) { measure_all(s, fm::GeodesicMethod::kExact); }
void BM_AllFour_Dijkstra(benchmark::State& s) { measure_all(s, fm::GeodesicMethod::kDijkstra); }

// One-off per mesh: topology (edges, adjacency, boundary loops).
void BM_Precompute(benchmark::State& state) {
  for (auto _ : state) {
    fm::FaceMeasurer measurer(head().mesh);
    benchmark::DoNotOptimize(&measurer);
  }
}

template <int Which>
void BM_Single(benchmark::State& state) {
  fm::FaceMeasurer measurer(head().mesh);
  fm::MeasurementParams p;
  auto snapped = fm::snap_landmarks(head().mesh, head().landmarks, p.max_snap_m);
  std::vector<double> curve;
  for (auto _ : state) {
    if constexpr (Which == 0) benchmark::DoNotOptimize(measurer.morpho_e(*snapped, p, curve));
    if constexpr (Which == 1) benchmark::DoNotOptimize(measurer.morpho_g(*snapped, p, curve));
    if constexpr (Which == 2) benchmark::DoNotOptimize(measurer.annuli(*snapped, p));
    if constexpr (Which == 3) benchmark::DoNotOptimize(measurer.ab(*snapped, p));
    if constexpr (Which == 4) benchmark::DoNotOptimize(fm::snap_landmarks(head().mesh, head().landmarks, 0.005));
  }
}

}  // namespace

BENCHMARK(BM_AllFour_Exact)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_AllFour_Dijkstra)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Precompute)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Single<0>)->Name("BM_MorphoE")->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Single<1>)->Name("BM_MorphoG_Exact")->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Single<2>)->Name("BM_Annuli")->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Single<3>)->Name("BM_AB_Exact")->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Single<4>)->Name("BM_SnapLandmarks")->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
