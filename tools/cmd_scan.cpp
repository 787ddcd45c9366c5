// facemorph scan DIR [--mesh-out M.ply] [--landmarks-out L.json] [--json] [--profile-json P.json]
//                    [--model FILE]
// The whole chain with no manual step, a thin wrapper over the scan pipeline the daemon runs
// (scan/scan_session.h): recording -> reconstruction -> shape model fit (the four landmarks) ->
// the four measurements. A scan that cannot be trusted (too few frames fused, the model does
// not fit, a landmark's neighbourhood is missing) says why and prints no numbers (exit status 3).
#include <cstdio>
#include <memory>
#include <string>

#include "scan/model_files.h"
#include "scan/scan_json.h"
#include "storage/files/atomic_write.h"
#include "storage/files/landmarks_json.h"
#include "storage/files/ply.h"
#include "tools/commands.h"
#include "tools/measurement_report.h"
#include "tools/pipeline_steps.h"
#include "tools/pose_steps.h"

namespace fm::tools {
namespace {

struct ScanOptions {
  std::string dir, mesh_out, landmarks_out, profile_json, model;
  HeadFinderOptions head;
  RecordingOptions recording;
  bool json = false;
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
  auto model = scan::load_shape_model(o.model);  // before the long reconstruction: fail fast
  if (!model) return fail(model.error().message, kExitBadInput);
  auto face = head_finder_model(o.head);
  if (!face) return fail(face.error().message, kExitBadInput);
  auto replay = replay_options(o.recording);
  if (!replay) return fail(replay.error().message, kExitBadInput);
  auto run = reconstruct_recording(o.dir, *face ? &**face : nullptr, nullptr, &model->model, *replay);
  if (!run) return fail(run.error().message, reconstruction_exit_status(run.error()));
  if (!o.mesh_out.empty()) {
    if (auto s = write_ply(o.mesh_out, run->mesh()); !s) return fail(s.error().message, kExitBadInput);
  }
  scan::ScanSession& session = *run->session;
  session.set_measure_params(o.params);
  const scan::ScanVerdict v = session.label_and_measure();
  add_verdict_timings(run->profile, v);
  if (!o.profile_json.empty()) {
    if (auto s = write_file_atomic(o.profile_json, run->profile.dump(2) + "\n"); !s) return fail(s.error().message, kExitBadInput);
  }
  const scan::FrameSummary frames = session.frame_summary();
  if (!v.trusted) {
    if (o.json) std::printf("%s\n", scan::verdict_to_json(frames, v, session.config().measure).dump(2).c_str());
    return fail("the scan cannot be trusted: " + join(v.reasons), kExitNotMeasurable);
  }
  if (!o.landmarks_out.empty()) {
    if (auto s = write_landmarks_json(o.landmarks_out, v.fit->on_target); !s) return fail(s.error().message, kExitBadInput);
  }
  if (o.json) {
    std::printf("%s\n", scan::verdict_to_json(frames, v, session.config().measure).dump(2).c_str());
    return kExitOk;
  }
  const ssm::ShapeFit& fit = *v.fit;
  std::printf("facemorph scan: %s\n", run->summary.c_str());
  std::printf("landmarks: shape model fit rms %.2f mm, %.0f %% inliers, confidence %.2f / %.2f / %.2f / %.2f\n",
              fit.rms_m * 1e3, 100 * fit.inlier_share, fit.confidence[0], fit.confidence[1], fit.confidence[2],
              fit.confidence[3]);
  std::printf("%s", measurements_to_text(*v.measurements).c_str());
  if (!v.ab_reason.empty()) std::printf("AB is not trusted: %s\n", v.ab_reason.c_str());
  return kExitOk;
}

}  // namespace

void add_scan_command(CLI::App& app, Runner& chosen) {
  auto o = std::make_shared<ScanOptions>();
  CLI::App* sub = app.add_subcommand("scan", "recording in, four measurements out: reconstruct, label, measure");
  sub->add_option("dir", o->dir, "recording directory (fakenect format; our facemorph.json sidecar is optional)")->required();
  sub->add_option("--mesh-out", o->mesh_out, "write the reconstructed mesh (PLY)");
  sub->add_option("--landmarks-out", o->landmarks_out, "write the automatic landmarks (JSON)");
  sub->add_option("--profile-json", o->profile_json, "write frame counts and stage timings");
  sub->add_option("--model", o->model, std::string("shape model file (default: $") + scan::kShapeModelEnv + ", then next to the binary)");
  sub->add_flag("--json", o->json, "print one JSON object: the keys of features --json, plus landmarks_fitted and quality");
  sub->add_option("--lambda-nose", o->params.lambda_nose, "AB: nose sphere radius / D_eye (the paper's Figure 6)")
      ->check(CLI::Range(0.5, 3.0))
      ->capture_default_str();
  sub->add_option("--lambda-chin", o->params.lambda_chin, "AB: chin sphere radius / D_eye (the paper's Figure 6)")
      ->check(CLI::Range(0.5, 3.0))
      ->capture_default_str();
  add_head_finder_options(*sub, o->head);
  add_recording_options(*sub, o->recording);
  sub->callback([o, &chosen] { chosen = [o] { return run_scan(*o); }; });
}

}  // namespace fm::tools
