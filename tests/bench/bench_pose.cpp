// Head pose + Kalman filter + face segmentation per frame (issue 6: at most 8 ms a frame on one
// core). The scene: a generated head turning +-40 deg over 60 simulated Kinect v1 frames at
// 0.8 m, wall behind. BM_TrackFrame is HeadTracker::process (crop, pyramid of the crop, pose
// from the prediction, filter, mask); BM_Hypotheses the same without a prior (five yaw
// hypotheses, the cost of (re)acquisition); BM_LoadRaw the shared raw -> metres step.
#include <benchmark/benchmark.h>

#include <cstdint>
#include <vector>

#include "algo/pose/head_tracker.h"
#include "sim/acquisition.h"
#include "sim/head_generator.h"
#include "sim/kinect_simulator.h"
#include "storage/files/face_model_file.h"

namespace {

using namespace fm;

struct Scene {
  std::vector<std::vector<std::uint16_t>> frames;
  pose::FaceModel model;
};

const Scene& scene() {
  static const Scene s = [] {
    Scene sc;
    auto m = read_face_model(FM_FACE_MODEL_FILE);
    if (!m) std::abort();
    sc.model = std::move(*m);
    const sim::GeneratedHead head = sim::generate_head(sim::HeadParams{});
    sim::AcquisitionParams acq;
    acq.frames = 60;
    sim::SessionRenderer r(head.mesh, head.landmarks, acq, sim::KinectParams{});
    for (int f = 0; f < r.num_frames(); ++f) {
      sc.frames.emplace_back(static_cast<std::size_t>(640 * 480));
      r.render(f, sc.frames.back());
    }
    return sc;
  }();
  return s;
}

pose::HeadTrackerConfig config() {
  pose::HeadTrackerConfig c;
  c.intrinsics = Intrinsics{};
  return c;
}

void BM_TrackFrame(benchmark::State& state) {
  const Scene& sc = scene();
  recon::FramePyramid pyr(Intrinsics{}, recon::PreprocessParams{});
  pose::HeadTracker tracker(config(), sc.model);
  std::size_t f = 0;
  for (auto _ : state) {
    state.PauseTiming();
    pyr.load_raw(sc.frames[f]);
    f = (f + 1) % sc.frames.size();
    if (f == 0) tracker.reset();
    state.ResumeTiming();
    benchmark::DoNotOptimize(tracker.process(pyr, 1.0f / 30.0f));
  }
}
BENCHMARK(BM_TrackFrame)->Unit(benchmark::kMillisecond);

void BM_Hypotheses(benchmark::State& state) {
  const Scene& sc = scene();
  recon::FramePyramid pyr(Intrinsics{}, recon::PreprocessParams{});
  pose::HeadTracker tracker(config(), sc.model);
  std::size_t f = 0;
  for (auto _ : state) {
    state.PauseTiming();
    pyr.load_raw(sc.frames[f]);
    f = (f + 1) % sc.frames.size();
    tracker.reset();
    state.ResumeTiming();
    benchmark::DoNotOptimize(tracker.process(pyr, 1.0f / 30.0f));
  }
}
BENCHMARK(BM_Hypotheses)->Unit(benchmark::kMillisecond);

void BM_LoadRaw(benchmark::State& state) {
  const Scene& sc = scene();
  recon::FramePyramid pyr(Intrinsics{}, recon::PreprocessParams{});
  for (auto _ : state) pyr.load_raw(sc.frames[0]);
}
BENCHMARK(BM_LoadRaw)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
