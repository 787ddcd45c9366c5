// The reconstruction core per stage (issue 5: preprocess + track + integrate + raycast at most
// 15 ms a frame on one core; Poisson at most 1 s). The scene is the product's protocol: a
// generated head turning +-40 deg over 150 simulated Kinect v1 frames at 0.8 m, wall behind,
// default configuration (160^3 voxels of 2 mm). Stage benchmarks run on the state reached after
// kWarmFrames frames (the model then holds the face); BM_Session runs the whole scan.
// Run: make bench.
#include <benchmark/benchmark.h>

#include <cstdint>
#include <vector>

#include "algo/recon/reconstructor.h"
#include "algo/surface/poisson_reconstructor.h"
#include "sim/acquisition.h"
#include "sim/head_generator.h"
#include "sim/kinect_simulator.h"

namespace {

using namespace fm;
using namespace fm::recon;

constexpr int kWarmFrames = 40;

struct Scene {
  std::vector<std::vector<std::uint16_t>> frames;
  ReconstructorConfig cfg;
};

const Scene& scene() {
  static const Scene s = [] {
    Scene sc;
    const sim::GeneratedHead head = sim::generate_head(sim::HeadParams{});
    sim::SessionRenderer r(head.mesh, head.landmarks, sim::AcquisitionParams{}, sim::KinectParams{});
    for (int f = 0; f < r.num_frames(); ++f) {
      sc.frames.emplace_back(static_cast<std::size_t>(sc.cfg.intrinsics.width * sc.cfg.intrinsics.height));
      r.render(f, sc.frames.back());
    }
    return sc;
  }();
  return s;
}

// A reconstructor that has processed the first kWarmFrames frames.
const Reconstructor& warm() {
  static const Reconstructor* rec = [] {
    auto* r = new Reconstructor(scene().cfg);
    for (int f = 0; f < kWarmFrames; ++f) (void)r->process_frame(scene().frames[static_cast<std::size_t>(f)]);
    return r;
  }();
  return *rec;
}

const std::vector<std::uint16_t>& next_frame() { return scene().frames[kWarmFrames]; }

// As the Reconstructor does it: conversion, head ROI, flying pixels and sphere mask inside the
// sphere's box, bilateral filter, pyramid, maps.
void BM_Preprocess(benchmark::State& state) {
  const ReconstructorConfig& cfg = scene().cfg;
  FramePyramid frame(cfg.intrinsics, cfg.preprocess);
  for (auto _ : state) {
    frame.convert_raw(next_frame());
    const HeadRoi roi = find_head_roi(frame.converted_m(), frame.intrinsics(0), cfg.roi);
    if (!roi.found) state.SkipWithError("no head");
    (void)frame.keep_sphere(roi.centre_cam, roi.radius_m);
    frame.build_levels();
    (void)frame.drop_points_below(roi.centre_cam.y() + cfg.roi.track_below_centre_m);
    benchmark::DoNotOptimize(frame.valid_points());
  }
}

// The parts of the preprocessing, for finding where its time goes.
void BM_PreprocessParts(benchmark::State& state) {
  const ReconstructorConfig& cfg = scene().cfg;
  FramePyramid frame(cfg.intrinsics, cfg.preprocess);
  const int part = static_cast<int>(state.range(0));
  frame.load_raw(next_frame());
  const HeadRoi roi = find_head_roi(frame.depth_m(), frame.intrinsics(0), cfg.roi);
  (void)frame.mask_outside_sphere(roi.centre_cam, roi.radius_m);
  for (auto _ : state) {
    switch (part) {
      case 0: frame.convert_raw(next_frame()); break;
      case 1: benchmark::DoNotOptimize(find_head_roi(frame.converted_m(), frame.intrinsics(0), cfg.roi)); break;
      case 2: benchmark::DoNotOptimize(frame.keep_sphere(roi.centre_cam, roi.radius_m)); break;
      case 3: frame.build_levels(); break;
      default: benchmark::DoNotOptimize(frame.drop_points_below(roi.centre_cam.y() + cfg.roi.track_below_centre_m));
    }
  }
  static const char* const kNames[] = {"convert_raw", "head_roi", "keep_sphere", "build_levels", "drop_below"};
  state.SetLabel(kNames[part]);
}

// ICP of the next frame against the warm model.
void BM_Track(benchmark::State& state) {
  const ReconstructorConfig& cfg = scene().cfg;
  const Reconstructor& rec = warm();
  FramePyramid frame(cfg.intrinsics, cfg.preprocess);
  frame.load_raw(next_frame());
  const HeadRoi roi = find_head_roi(frame.depth_m(), frame.intrinsics(0), cfg.roi);
  (void)frame.mask_outside_sphere(roi.centre_cam, roi.radius_m);
  frame.build_levels();
  (void)frame.drop_points_below(roi.centre_cam.y() + cfg.roi.track_below_centre_m);
  IcpWorkspace ws(cfg.intrinsics);
  for (auto _ : state) {
    const IcpResult r = icp_track(cfg.icp, rec.model(), frame, rec.model().T_world_cam, rec.volume().centre(), ws);
    benchmark::DoNotOptimize(r.inliers);
  }
}

// Fusing one frame into (a copy of) the warm volume; the weights are capped, so every
// iteration costs the same.
void BM_Integrate(benchmark::State& state) {
  const ReconstructorConfig& cfg = scene().cfg;
  const Reconstructor& rec = warm();
  TsdfVolume volume = rec.volume();
  DepthTiles tiles(cfg.intrinsics.width, cfg.intrinsics.height);
  int updated = 0;
  for (auto _ : state) {
    updated = volume.integrate(rec.frame().depth_m(), rec.frame().intrinsics(0), rec.model().T_world_cam, tiles);
    benchmark::DoNotOptimize(updated);
  }
  state.counters["voxels_updated"] = updated;
  state.counters["blocks_near_surface"] = volume.blocks_near_surface();
  state.counters["blocks_visited"] = volume.blocks_visited();
}

void BM_Raycast(benchmark::State& state) {
  const ReconstructorConfig& cfg = scene().cfg;
  const Reconstructor& rec = warm();
  ModelPyramid model(cfg.intrinsics, cfg.raycast.level);
  DepthTiles tiles(cfg.intrinsics.width, cfg.intrinsics.height);
  tiles.build(rec.frame().depth_m());
  const RaycastGuide guide{rec.frame().depth_m(), &tiles};  // as the reconstructor casts
  for (auto _ : state) {
    raycast(rec.volume(), rec.model().T_world_cam, cfg.raycast, model, guide);
    benchmark::DoNotOptimize(model.hits);
  }
  state.counters["hits"] = model.hits;
}

// Without the guide: every pixel of the cube's footprint, from the cube's entry.
void BM_RaycastUnguided(benchmark::State& state) {
  const ReconstructorConfig& cfg = scene().cfg;
  const Reconstructor& rec = warm();
  ModelPyramid model(cfg.intrinsics, cfg.raycast.level);
  for (auto _ : state) {
    raycast(rec.volume(), rec.model().T_world_cam, cfg.raycast, model);
    benchmark::DoNotOptimize(model.hits);
  }
  state.counters["hits"] = model.hits;
}

// The whole 150-frame scan, per frame (the sum of the four stages, in the order the product
// runs them), and the one-off Poisson step after it.
void BM_Session(benchmark::State& state) {
  const ReconstructorConfig& cfg = scene().cfg;
  Reconstructor rec(cfg);
  int fused = 0;
  for (auto _ : state) {
    rec.reset();
    fused = 0;
    for (const auto& f : scene().frames) fused += rec.process_frame(f).fused ? 1 : 0;
  }
  state.counters["frames_fused"] = fused;
  state.counters["ms_per_frame"] = benchmark::Counter(static_cast<double>(scene().frames.size()) * 1e-3,
                                                      benchmark::Counter::kIsIterationInvariantRate |
                                                          benchmark::Counter::kInvert);
}

void BM_Poisson(benchmark::State& state) {
  const Reconstructor& rec = warm();
  std::vector<Vec3> points, normals;
  rec.extract_points(points, normals);
  PoissonReconstructor poisson{PoissonConfig{}};
  TriMesh mesh;
  for (auto _ : state) {
    auto stats = poisson.reconstruct(points, normals, {}, mesh);
    if (!stats) state.SkipWithError(stats.error().message.c_str());
    benchmark::DoNotOptimize(mesh.vertices.data());
  }
  state.counters["points"] = static_cast<double>(points.size());
}

}  // namespace

BENCHMARK(BM_Preprocess)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PreprocessParts)->DenseRange(0, 4)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Track)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Integrate)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Raycast)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RaycastUnguided)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Session)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK(BM_Poisson)->Unit(benchmark::kMillisecond)->Iterations(2);
BENCHMARK_MAIN();
