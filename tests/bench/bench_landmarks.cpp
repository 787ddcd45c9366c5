// Landmark fitting (issue 7: at most 300 ms on this machine): the committed face model fitted
// to a held-out generated head cut to the face and neck (about the size and resolution of a
// reconstruction), including the per-mesh precompute (triangle grid, boundary). Run: make bench.
#include <cstdio>
#include <cstdlib>

#include <benchmark/benchmark.h>

#include "algo/ssm/fit_shape_model.h"
#include "sim/head_generator.h"
#include "storage/files/shape_model_file.h"

namespace {

struct Fixture {
  fm::ssm::ShapeModel model;
  fm::TriMesh scan;
  fm::TriMesh full_head;  // 75 623 vertices, ~151k faces: larger than a reconstruction (~124k faces)
};

const Fixture& fixture() {
  static const Fixture f = [] {
    Fixture out;
    auto m = fm::read_shape_model(FM_SHAPE_MODEL_FILE);
    if (!m) {
      std::fprintf(stderr, "%s\n", m.error().message.c_str());
      std::abort();
    }
    out.model = std::move(*m);
    fm::sim::HeadParams p;
    p.identity_seed = 3;
    p.fat = 0.5;
    const fm::sim::GeneratedHead h = fm::sim::generate_head(p);
    out.full_head = h.mesh;
    const double r = 1.8 * (h.landmarks.left_eye - h.landmarks.right_eye).norm();
    std::vector<std::int32_t> remap(h.mesh.num_vertices(), -1);
    for (const fm::Face& t : h.mesh.faces) {
      const fm::Vec3 c = (h.mesh.vertices[fm::ix(t[0])] + h.mesh.vertices[fm::ix(t[1])] + h.mesh.vertices[fm::ix(t[2])]) / 3;
      const fm::Vec3 n = (h.mesh.vertices[fm::ix(t[1])] - h.mesh.vertices[fm::ix(t[0])])
                             .cross(h.mesh.vertices[fm::ix(t[2])] - h.mesh.vertices[fm::ix(t[0])]);
      if ((c - h.landmarks.nose_tip).norm() > r || n.normalized().z() < -0.3) continue;
      fm::Face g{};
      for (std::size_t k = 0; k < 3; ++k) {
        auto& id = remap[fm::ix(t[k])];
        if (id < 0) {
          id = static_cast<std::int32_t>(out.scan.vertices.size());
          out.scan.vertices.push_back(h.mesh.vertices[fm::ix(t[k])]);
        }
        g[k] = id;
      }
      out.scan.faces.push_back(g);
    }
    return out;
  }();
  return f;
}

void BM_FitShapeModel(benchmark::State& state) {
  const Fixture& f = fixture();
  for (auto _ : state) {
    auto fit = fm::ssm::fit_shape_model(f.model, f.scan);
    if (!fit) state.SkipWithError(fit.error().message.c_str());
    benchmark::DoNotOptimize(fit);
  }
  state.counters["scan_faces"] = static_cast<double>(f.scan.num_faces());
  state.counters["model_points"] = static_cast<double>(f.model.num_surface_points);
}

void BM_FitShapeModel_FullHead(benchmark::State& state) {
  const Fixture& f = fixture();
  for (auto _ : state) {
    auto fit = fm::ssm::fit_shape_model(f.model, f.full_head);
    if (!fit) state.SkipWithError(fit.error().message.c_str());
    benchmark::DoNotOptimize(fit);
  }
  state.counters["scan_faces"] = static_cast<double>(f.full_head.num_faces());
}

BENCHMARK(BM_FitShapeModel)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FitShapeModel_FullHead)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
