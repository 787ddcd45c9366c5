// Release timings of issue 5 (not a CI test: DISABLED_, run with --gtest_also_run_disabled_tests).
#include <chrono>
#include <cstdio>
#include <random>

#include <gtest/gtest.h>

#include "algo/mesh/mesh_checks.h"
#include "algo/mesh/mesh_topology.h"
#include "algo/surface/compare_surfaces.h"
#include "algo/surface/poisson_reconstructor.h"
#include "algo/surface/trim_to_observed.h"
#include "sim/head_generator.h"

namespace fm {
namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// n points uniform by area on the front faces (normal.z > 0.2, above chin - 8 cm), 1 mm noise.
void sample_front(const sim::GeneratedHead& h, std::size_t n, std::vector<Vec3>& pts, std::vector<Vec3>& nrm) {
  std::vector<FaceId> front;
  std::vector<double> cum;
  for (std::size_t f = 0; f < h.mesh.num_faces(); ++f) {
    const Face& t = h.mesh.faces[f];
    const Vec3& a = h.mesh.vertices[ix(t[0])];
    const Vec3 fn = (h.mesh.vertices[ix(t[1])] - a).cross(h.mesh.vertices[ix(t[2])] - a);
    if (fn.normalized().z() <= 0.2 || a.y() <= h.landmarks.chin.y() - 0.08) continue;
    front.push_back(static_cast<FaceId>(f));
    cum.push_back((cum.empty() ? 0.0 : cum.back()) + 0.5 * fn.norm());
  }
  std::mt19937 rng(5u);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> g(0.0, 0.001);
  for (std::size_t i = 0; i < n; ++i) {
    const auto k = static_cast<std::size_t>(std::lower_bound(cum.begin(), cum.end(), u(rng) * cum.back()) - cum.begin());
    const Face& t = h.mesh.faces[ix(front[std::min(k, front.size() - 1)])];
    const Vec3 &a = h.mesh.vertices[ix(t[0])], &b = h.mesh.vertices[ix(t[1])], &c = h.mesh.vertices[ix(t[2])];
    double x = u(rng), y = u(rng);
    if (x + y > 1.0) x = 1.0 - x, y = 1.0 - y;
    const Vec3 n3 = (b - a).cross(c - a).normalized();
    pts.push_back(a + x * (b - a) + y * (c - a) + g(rng) * n3);
    nrm.push_back(n3);
  }
}

TEST(SurfaceTiming, DISABLED_PoissonTrimCompareOnGeneratedHead) {
  const sim::GeneratedHead head = sim::generate_head(sim::HeadParams{});
  std::vector<Vec3> pts, nrm;
  sample_front(head, 80000, pts, nrm);
  PoissonConfig cfg;  // defaults: 128 cells, 4 levels, 20 CG iterations
  cfg.max_points = pts.size();
  PoissonReconstructor rec(cfg);
  TriMesh closed;
  for (int run = 0; run < 3; ++run) {
    const auto t0 = std::chrono::steady_clock::now();
    auto st = rec.reconstruct(pts, nrm, {}, closed);
    ASSERT_TRUE(st.ok());
    std::printf("poisson run %d: %.3f s, %zu points, grid %dx%dx%d, h %.2f mm, %zu V %zu F, it %d/%d/%d/%d, res %.1e\n",
                run, seconds_since(t0), pts.size(), st->nx, st->ny, st->nz, st->cell_m * 1e3, closed.num_vertices(),
                closed.num_faces(), st->cg_iterations[0], st->cg_iterations[1], st->cg_iterations[2],
                st->cg_iterations[3], st->relative_residual);
  }
  TrimParams tp;
  tp.density_radius_m = 0.005;
  auto t1 = std::chrono::steady_clock::now();
  auto trimmed = trim_to_observed(closed, pts, tp);
  const double trim_s = seconds_since(t1);
  ASSERT_TRUE(trimmed.ok()) << trimmed.error().message;
  const MeshTopology topo(*trimmed);
  std::printf("trim: %.3f s, %zu V, %s\n", trim_s, trimmed->num_vertices(), check_mesh(*trimmed, topo).summary().c_str());
  t1 = std::chrono::steady_clock::now();
  auto cmp = compare_surfaces(*trimmed, head.mesh, head.landmarks.nose_tip, 0.08);
  const double cmp_s = seconds_since(t1);
  ASSERT_TRUE(cmp.ok());
  std::printf("compare trimmed (%zu V) vs head (%zu V, %zu F): %.3f s, %d it, mean %.3f mm, p95 %.3f mm, compl %.4f\n",
              trimmed->num_vertices(), head.mesh.num_vertices(), head.mesh.num_faces(), cmp_s, cmp->icp_iterations,
              cmp->distance.mean * 1e3, cmp->distance.p95 * 1e3, cmp->completeness);
  t1 = std::chrono::steady_clock::now();
  auto self = compare_surfaces(head.mesh, head.mesh, head.landmarks.nose_tip, 0.08);
  std::printf("compare head vs head: %.3f s, %d it\n", seconds_since(t1), self->icp_iterations);
}

}  // namespace
}  // namespace fm
