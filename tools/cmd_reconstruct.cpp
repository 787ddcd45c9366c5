// facemorph reconstruct DIR --out mesh.ply [--profile-json stats.json]
// A recording (fakenect format) -> TSDF fusion with ICP tracking -> oriented points -> screened
// Poisson -> trimmed to the observed face and neck -> PLY (metres, head frame).
#include <sys/resource.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "algo/mesh/mesh_checks.h"
#include "algo/recon/reconstructor.h"
#include "algo/surface/poisson_reconstructor.h"
#include "algo/surface/trim_to_observed.h"
#include "drivers/depth/fakenect_recording.h"
#include "storage/files/atomic_write.h"
#include "storage/files/ply.h"
#include "tools/commands.h"

namespace fm::tools {
namespace {

using Clock = std::chrono::steady_clock;

struct ReconstructOptions {
  std::string dir, out, profile_json;
};

int fail(const std::string& what, int status) {
  std::fprintf(stderr, "facemorph reconstruct: %s\n", what.c_str());
  return status;
}

double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

// Times the stages of each frame: the clock lives here, not in algo.
class StageTimer final : public recon::StageObserver {
 public:
  explicit StageTimer(std::size_t frames) {
    for (auto& v : ms_) v.reserve(frames);
  }
  void start() noexcept { last_ = Clock::now(); }
  void stage_done(recon::Stage stage) noexcept override {
    const auto now = Clock::now();
    auto& v = ms_[static_cast<std::size_t>(stage)];
    if (v.size() < v.capacity()) v.push_back(std::chrono::duration<double, std::milli>(now - last_).count());
    last_ = now;
  }
  const std::vector<double>& samples(recon::Stage s) const { return ms_[static_cast<std::size_t>(s)]; }

 private:
  std::array<std::vector<double>, 4> ms_;
  Clock::time_point last_;
};

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const auto i = static_cast<std::size_t>(pos);
  const double f = pos - static_cast<double>(i);
  return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
}

double peak_rss_mb() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return static_cast<double>(ru.ru_maxrss) / 1024.0;  // Linux reports KiB
}

int run_reconstruct(const ReconstructOptions& o) {
  const auto t_start = Clock::now();
  auto src = ReplaySource::open(o.dir);
  if (!src) return fail(src.error().message, kExitBadInput);
  recon::ReconstructorConfig cfg;
  cfg.intrinsics = (*src)->info().intrinsics;
  recon::Reconstructor rec(cfg);
  std::vector<std::uint16_t> raw(static_cast<std::size_t>(cfg.intrinsics.width) *
                                 static_cast<std::size_t>(cfg.intrinsics.height));
  StageTimer timer((*src)->num_frames());
  int total = 0, fused = 0, lost = 0, no_head = 0;
  for (;;) {
    auto meta = (*src)->read(raw);
    if (!meta) return fail(meta.error().message, kExitBadInput);
    if (!meta->has_value()) break;
    ++total;
    timer.start();
    const recon::FrameResult r = rec.process_frame(raw, &timer);
    fused += r.fused;
    no_head += !r.head_found;
    lost += r.head_found && r.quality == recon::TrackQuality::kLost;
  }
  if (fused == 0) return fail("no head in view in any of the " + std::to_string(total) + " frames", 3);
  std::vector<Vec3> points, normals;
  rec.extract_points(points, normals);
  if (points.size() < 1000) return fail("too little surface was fused (" + std::to_string(points.size()) + " points)", 3);
  const auto t_poisson = Clock::now();
  PoissonReconstructor poisson(PoissonConfig{});
  TriMesh closed;
  auto stats = poisson.reconstruct(points, normals, {}, closed);
  if (!stats) return fail(stats.error().message, 3);
  const double poisson_ms = ms_since(t_poisson);
  const auto t_trim = Clock::now();
  auto mesh = trim_to_observed(closed, points, TrimParams{});
  if (!mesh) return fail(mesh.error().message, 3);
  const double trim_ms = ms_since(t_trim);
  if (auto s = write_ply(o.out, *mesh); !s) return fail(s.error().message, kExitBadInput);
  const MeshReport report = check_mesh(*mesh, MeshTopology(*mesh));
  std::printf("facemorph reconstruct: %d frames, %d fused, %d lost, %d without a head; %zu points -> %zu vertices (%s) -> %s\n",
              total, fused, lost, no_head, points.size(), mesh->num_vertices(),
              report.is_clean_face_mesh() ? "clean" : "NOT clean", o.out.c_str());
  if (o.profile_json.empty()) return kExitOk;
  nlohmann::ordered_json j;
  j["frames_total"] = total;
  j["frames_fused"] = fused;
  j["frames_lost"] = lost;
  j["frames_without_head"] = no_head;
  const std::array<std::pair<const char*, recon::Stage>, 4> stages{
      {{"preprocess", recon::Stage::kPreprocess}, {"track", recon::Stage::kTrack},
       {"integrate", recon::Stage::kIntegrate}, {"raycast", recon::Stage::kRaycast}}};
  for (const auto& [name, stage] : stages) {
    j[name] = {{"median_ms", percentile(timer.samples(stage), 0.5)}, {"p95_ms", percentile(timer.samples(stage), 0.95)}};
  }
  j["points"] = points.size();
  j["poisson_ms"] = poisson_ms;
  j["trim_ms"] = trim_ms;
  j["mesh"] = {{"vertices", mesh->num_vertices()}, {"faces", mesh->num_faces()}, {"clean_face_mesh", report.is_clean_face_mesh()}};
  j["total_s"] = ms_since(t_start) / 1e3;
  j["peak_rss_mb"] = peak_rss_mb();
  if (auto s = write_file_atomic(o.profile_json, j.dump(2) + "\n"); !s) return fail(s.error().message, kExitBadInput);
  return kExitOk;
}

}  // namespace

void add_reconstruct_command(CLI::App& app, Runner& chosen) {
  auto o = std::make_shared<ReconstructOptions>();
  CLI::App* sub = app.add_subcommand("reconstruct", "face and neck mesh from a depth recording");
  sub->add_option("dir", o->dir, "recording directory (fakenect format with facemorph.json)")->required();
  sub->add_option("--out", o->out, "output mesh (PLY, metres, head frame)")->required();
  sub->add_option("--profile-json", o->profile_json, "write frame counts, stage timings and peak memory");
  sub->callback([o, &chosen] { chosen = [o] { return run_reconstruct(*o); }; });
}

}  // namespace fm::tools
