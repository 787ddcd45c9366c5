// facemorph scan DIR [--mesh-out M.ply] [--landmarks-out L.json] [--json] [--profile-json P.json]
//                    [--model FILE]
// The whole chain with no manual step: recording -> reconstruction -> shape model fit (the four
// landmarks) -> the four measurements. A scan that cannot be trusted (too few frames fused, the
// model does not fit, a landmark's neighbourhood is missing) says why and prints no numbers
// (exit status 3).
#include <chrono>
#include <cstdio>
#include <memory>
#include <string>

#include "algo/features/face_measurements.h"
#include "algo/mesh/mesh_checks.h"
#include "algo/ssm/fit_shape_model.h"
#include "storage/files/atomic_write.h"
#include "storage/files/landmarks_json.h"
#include "storage/files/ply.h"
#include "tools/pose_steps.h"
#include "tools/commands.h"
#include "tools/landmark_steps.h"
#include "tools/measurement_report.h"
#include "tools/pipeline_steps.h"

namespace fm::tools {
namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

struct ScanOptions {
  std::string dir, mesh_out, landmarks_out, profile_json, model;
  HeadFinderOptions head;
  bool json = false;
  double min_fused_share = 0.5;
  MeasurementParams params;
};

int fail(const std::string& what, int status) {
  std::fprintf(stderr, "facemorph scan: %s\n", what.c_str());
  return status;
}

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : "; ") + x;
  return s;
}

int run_scan(const ScanOptions& o) {
  auto model = load_shape_model(o.model);  // before the long reconstruction: fail fast
  if (!model) return fail(model.error().message, kExitBadInput);
  auto face = head_finder_model(o.head);
  if (!face) return fail(face.error().message, kExitBadInput);
  auto run = reconstruct_recording(o.dir, *face ? &**face : nullptr);
  if (!run) return fail(run.error().message, reconstruction_exit_status(run.error()));
  if (!o.mesh_out.empty()) {
    if (auto s = write_ply(o.mesh_out, run->mesh); !s) return fail(s.error().message, kExitBadInput);
  }
  nlohmann::ordered_json& prof = run->profile;
  const auto t_fit = Clock::now();
  auto fit = ssm::fit_shape_model(model->model, run->mesh);
  const double fit_ms = ms_since(t_fit);
  prof["landmarks_ms"] = fit_ms;
  nlohmann::ordered_json quality;
  const int total = prof["frames_total"].get<int>(), fused = prof["frames_fused"].get<int>();
  quality["frames_total"] = total;
  quality["frames_fused"] = fused;
  quality["frames_lost"] = prof["frames_lost"];
  quality["frames_without_head"] = prof["frames_without_head"];
  std::vector<std::string> doubts;
  if (fused < o.min_fused_share * total) {
    doubts.push_back("only " + std::to_string(fused) + " of " + std::to_string(total) + " frames were fused");
  }
  if (fit) {
    quality["fit"] = fit_to_json(*fit);
    const auto d = fit_doubts(*fit);
    doubts.insert(doubts.end(), d.begin(), d.end());
  } else {
    doubts.push_back(fit.error().message);
  }
  Result<FaceMeasurements> m = make_error(ErrorCode::kNotFound, "not measured");
  const MeasurementParams& p = o.params;
  double measure_ms = 0.0;
  if (doubts.empty()) {
    const auto t_measure = Clock::now();
    FaceMeasurer measurer(run->mesh);
    m = measurer.measure(fit->on_target, p);
    measure_ms = ms_since(t_measure);
    if (!m) doubts.push_back(m.error().message);
  }
  // An AB whose path does not run below the chin is not the paper's AB: the scan reports it,
  // flagged, and does not count it as trusted; the other three measurements stand.
  const std::string ab_doubt = m ? ab_path_doubt(*m) : std::string("not measured");
  prof["measure_ms"] = measure_ms;
  prof["after_last_frame_ms"] = prof["poisson_ms"].get<double>() + prof["trim_ms"].get<double>() + fit_ms + measure_ms;
  quality["trusted"] = doubts.empty();
  quality["reasons"] = doubts;
  quality["ab_trusted"] = doubts.empty() && ab_doubt.empty();
  if (!ab_doubt.empty()) quality["ab_reason"] = ab_doubt;
  if (!o.profile_json.empty()) {
    if (auto s = write_file_atomic(o.profile_json, prof.dump(2) + "\n"); !s) return fail(s.error().message, kExitBadInput);
  }
  if (!doubts.empty()) {
    if (o.json) std::printf("%s\n", nlohmann::ordered_json{{"quality", quality}}.dump(2).c_str());
    return fail("the scan cannot be trusted: " + join(doubts), kExitNotMeasurable);
  }
  if (!o.landmarks_out.empty()) {
    if (auto s = write_landmarks_json(o.landmarks_out, fit->on_target); !s) return fail(s.error().message, kExitBadInput);
  }
  if (o.json) {
    auto j = measurements_to_json(*m, p);
    j["landmarks_fitted"] = landmarks_to_json_object(fit->on_target);
    j["quality"] = quality;
    std::printf("%s\n", j.dump(2).c_str());
    return kExitOk;
  }
  std::printf("facemorph scan: %s\n", run->summary.c_str());
  std::printf("landmarks: shape model fit rms %.2f mm, %.0f %% inliers, confidence %.2f / %.2f / %.2f / %.2f\n",
              fit->rms_m * 1e3, 100 * fit->inlier_share, fit->confidence[0], fit->confidence[1], fit->confidence[2],
              fit->confidence[3]);
  std::printf("%s", measurements_to_text(*m).c_str());
  if (!ab_doubt.empty()) std::printf("AB is not trusted: %s\n", ab_doubt.c_str());
  return kExitOk;
}

}  // namespace

void add_scan_command(CLI::App& app, Runner& chosen) {
  auto o = std::make_shared<ScanOptions>();
  CLI::App* sub = app.add_subcommand("scan", "recording in, four measurements out: reconstruct, label, measure");
  sub->add_option("dir", o->dir, "recording directory (fakenect format with facemorph.json)")->required();
  sub->add_option("--mesh-out", o->mesh_out, "write the reconstructed mesh (PLY)");
  sub->add_option("--landmarks-out", o->landmarks_out, "write the automatic landmarks (JSON)");
  sub->add_option("--profile-json", o->profile_json, "write frame counts and stage timings");
  sub->add_option("--model", o->model, std::string("shape model file (default: $") + kShapeModelEnv + ", then next to the binary)");
  sub->add_flag("--json", o->json, "print one JSON object: the keys of features --json, plus landmarks_fitted and quality");
  sub->add_option("--lambda-nose", o->params.lambda_nose, "AB: nose sphere radius / D_eye (the paper's Figure 6)")
      ->check(CLI::Range(0.5, 3.0))
      ->capture_default_str();
  sub->add_option("--lambda-chin", o->params.lambda_chin, "AB: chin sphere radius / D_eye (the paper's Figure 6)")
      ->check(CLI::Range(0.5, 3.0))
      ->capture_default_str();
  add_head_finder_options(*sub, o->head);
  sub->callback([o, &chosen] { chosen = [o] { return run_scan(*o); }; });
}

}  // namespace fm::tools
