// facemorph demo [--out DIR] [--frames N] [--json]: the main job on a built-in default, no
// hardware: a generated head is recorded by the simulated Kinect v1 turning left and right,
// the recording is reconstructed into a face mesh, the four landmarks are placed on it by the
// face shape model (as `facemorph scan` does), and the four measurements are taken on it and on
// the true head with its true landmarks. The landmark errors are measured against the true
// landmarks carried into the scan's frame by the rigid alignment of `compare`.
#include <array>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "algo/features/face_measurements.h"
#include "algo/surface/compare_surfaces.h"
#include "storage/files/landmarks_json.h"
#include "storage/files/ply.h"
#include "tools/pose_steps.h"
#include "tools/commands.h"
#include "tools/head_options.h"
#include "scan/model_files.h"
#include "scan/scan_json.h"
#include "scan/scan_trust.h"
#include "tools/measurement_report.h"
#include "tools/pipeline_steps.h"

namespace fm::tools {
namespace demo_command {  // this command's own names (fm_tools_lib is a unity build)
namespace {

namespace fs = std::filesystem;

struct DemoOptions {
  std::string out_dir = "demo-out";
  std::string model;  // face shape model file (default: found as landmark_steps.h says)
  int frames = 150;
  bool json = false;
  HeadFinderOptions head;
};

int fail(const std::string& what, int status) {
  std::fprintf(stderr, "facemorph demo: %s\n", what.c_str());
  return status;
}

// Only a recording this command wrote (a simulated sidecar) is replaced.
Status clear_previous_recording(const fs::path& dir) {
  std::error_code ec;
  if (!fs::exists(dir, ec)) return {};
  if (!fs::exists(dir / "facemorph.json", ec)) {
    return make_error(ErrorCode::kInvalidArgument, dir.string() + " exists and is not a facemorph recording: not touching it");
  }
  fs::remove_all(dir, ec);
  if (ec) return make_error(ErrorCode::kIo, "cannot remove " + dir.string() + ": " + ec.message());
  return {};
}

FaceLandmarks carry_over(const FaceLandmarks& lm, const SurfaceComparison& c) {
  // compare_surfaces: x_ref = R x_a + t, so x_a = R^T (x_ref - t).
  auto back = [&](const Vec3& x) -> Vec3 { return c.R_ref_a.transpose() * (x - c.t_ref_a); };
  return {back(lm.left_eye), back(lm.right_eye), back(lm.nose_tip), back(lm.chin)};
}

void print_row(const char* name, double truth, double recon, const char* unit) {
  std::printf("  %-9s %10.2f %10.2f %+8.2f %%   %s\n", name, truth, recon, 100.0 * (recon / truth - 1.0), unit);
}

int run_demo(const DemoOptions& o) {
  const fs::path out(o.out_dir);
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) return fail("cannot create " + out.string() + ": " + ec.message(), kExitBadInput);
  auto model = scan::load_shape_model(o.model);  // before the long part: fail fast
  if (!model) return fail(model.error().message, kExitBadInput);
  HeadChoice choice;
  choice.subject_seed = 1;
  choice.fat = 0.5;
  auto head = load_head(choice);
  if (!head) return fail(head.error().message, kExitInternal);
  if (auto s = write_ply(out / "head.ply", head->mesh); !s) return fail(s.error().message, kExitBadInput);
  if (auto s = write_landmarks_json(out / "landmarks.json", head->landmarks); !s) return fail(s.error().message, kExitBadInput);
  if (auto s = clear_previous_recording(out / "recording"); !s) return fail(s.error().message, kExitBadInput);
  SimulationSpec spec;
  spec.acq.frames = o.frames;
  spec.preview_png = (out / "frame0.png").string();
  auto frames = write_simulated_recording(*head, spec, out / "recording");
  if (!frames) return fail(frames.error().message, kExitInternal);
  auto face = head_finder_model(o.head);
  if (!face) return fail(face.error().message, kExitBadInput);
  auto run = reconstruct_recording(out / "recording", *face ? &**face : nullptr, nullptr, &model->model);
  if (!run) return fail(run.error().message, kExitInternal);
  if (auto s = write_ply(out / "reconstruction.ply", run->mesh()); !s) return fail(s.error().message, kExitBadInput);
  const double d_eye = (head->landmarks.left_eye - head->landmarks.right_eye).norm();
  auto cmp = compare_surfaces(run->mesh(), head->mesh, head->landmarks.nose_tip, 1.7 * d_eye);
  if (!cmp) return fail(cmp.error().message, kExitInternal);
  const MeasurementParams& p = run->session->config().measure;
  FaceMeasurer true_measurer(head->mesh);
  auto truth = true_measurer.measure(head->landmarks, p);
  if (!truth) return fail("true head: " + truth.error().message, kExitInternal);
  // The scan exactly as `facemorph scan` and the daemon take it (fit, trust rule, measurements).
  const scan::ScanVerdict v = run->session->label_and_measure();
  if (!v.trusted) {
    std::string why;
    for (const std::string& d : v.reasons) why += (why.empty() ? "" : "; ") + d;
    return fail("the scan cannot be trusted: " + why, kExitNotMeasurable);
  }
  const ssm::ShapeFit* fit = &*v.fit;
  const FaceMeasurements* measured = &*v.measurements;
  if (auto s = write_landmarks_json(out / "reconstruction_landmarks.json", fit->on_target); !s) {
    return fail(s.error().message, kExitBadInput);
  }
  const FaceLandmarks true_in_scan = carry_over(head->landmarks, *cmp);
  const std::array<std::pair<const char*, double>, 4> lm_err{
      {{"left_eye", (fit->on_target.left_eye - true_in_scan.left_eye).norm() * 1e3},
       {"right_eye", (fit->on_target.right_eye - true_in_scan.right_eye).norm() * 1e3},
       {"nose_tip", (fit->on_target.nose_tip - true_in_scan.nose_tip).norm() * 1e3},
       {"chin", (fit->on_target.chin - true_in_scan.chin).norm() * 1e3}}};
  if (o.json) {
    nlohmann::ordered_json j;
    j["head"] = head->description;
    j["reconstruction"] = run->profile;
    j["accuracy"] = {{"mean_mm", cmp->distance.mean * 1e3}, {"p95_mm", cmp->distance.p95 * 1e3},
                     {"completeness", cmp->completeness}};
    j["landmarks_source"] = "automatic (face shape model fit)";
    j["landmark_fit"] = scan::fit_to_json(*fit);
    for (const auto& [name, mm] : lm_err) j["landmark_error_mm"][name] = mm;
    j["true_head"] = measurements_to_json(*truth, p);
    j["reconstructed"] = measurements_to_json(*measured, p);
    std::printf("%s\n", j.dump(2).c_str());
    return kExitOk;
  }
  std::printf("facemorph demo: %s, simulated Kinect v1, %d frames turning +-40 deg at 0.8 m\n", head->description.c_str(), *frames);
  std::printf("  reconstruction: %s; %.1f s, peak %.0f MB\n", run->summary.c_str(), run->profile["total_s"].get<double>(),
              run->profile["peak_rss_mb"].get<double>());
  std::printf("  surface error within 1.7 D_eye of the nose: mean %.2f mm, p95 %.2f mm, completeness %.1f %%\n",
              cmp->distance.mean * 1e3, cmp->distance.p95 * 1e3, 100 * cmp->completeness);
  std::printf("  landmarks: automatic (shape model fit, rms %.2f mm); error against the truth: eyes %.1f / %.1f mm, "
              "nose tip %.1f mm, chin %.1f mm\n\n",
              fit->rms_m * 1e3, lm_err[0].second, lm_err[1].second, lm_err[2].second, lm_err[3].second);
  std::printf("  %-9s %10s %10s %10s\n", "", "true head", "scan", "diff");
  print_row("D_eye", truth->d_eye_m * 1e3, measured->d_eye_m * 1e3, "mm");
  print_row("Morpho_E", truth->morpho_e_m * 1e3, measured->morpho_e_m * 1e3, "mm");
  print_row("Morpho_G", truth->morpho_g_m * 1e3, measured->morpho_g_m * 1e3, "mm");
  print_row("Annuli", truth->annuli_m2 * 1e6, measured->annuli_m2 * 1e6, "mm2");
  print_row("AB", truth->ab.length_m * 1e3, measured->ab.length_m * 1e3, "mm");
  std::printf("\n  files in %s: head.ply, landmarks.json, recording/ (fakenect), frame0.png, reconstruction.ply,\n"
              "  reconstruction_landmarks.json\n",
              out.string().c_str());
  return kExitOk;
}

}  // namespace
}  // namespace demo_command

void add_demo_command(CLI::App& app, Runner& chosen) {
  using namespace demo_command;
  auto o = std::make_shared<DemoOptions>();
  CLI::App* sub = app.add_subcommand("demo", "simulated scan of a generated head: record, reconstruct, measure");
  sub->add_option("--out", o->out_dir, "output directory")->capture_default_str();
  sub->add_option("--frames", o->frames, "frames at 30 Hz")->check(CLI::Range(10, 600))->capture_default_str();
  sub->add_flag("--json", o->json, "print one JSON object");
  sub->add_option("--model", o->model, "face shape model file (default: the one installed with facemorph)");
  add_head_finder_options(*sub, o->head);
  sub->callback([o, &chosen] { chosen = [o] { return run_demo(*o); }; });
}

}  // namespace fm::tools
