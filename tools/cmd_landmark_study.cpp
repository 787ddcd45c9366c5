// facemorph landmark-study --out-csv FILE [--subjects 20] [--seed-base 1] [--work DIR]
//                          [--frames 150] [--model FILE] [--json]
// Automatic labelling and the full scan on simulated subjects (issue 7, "What it must show"):
// per subject, a generated head (identity seed seed-base + i, sex alternating, fat uniform in
// [0, 1] and size uniform in [0.9, 1.1] from std::mt19937(seed-base)) is recorded by the
// simulated Kinect v1, reconstructed, labelled by the shape model, and measured. The automatic
// landmarks are mapped into the true head's frame by the rigid ICP of compare_surfaces and
// compared with the true ones; the four measurements on the scan (automatic landmarks) are
// compared with those on the true head (true landmarks). One CSV row per subject, which
// `facemorph study --csv FILE --icc morpho_e_true:morpho_e_scan ...` turns into ICC(2,1).
// The default seeds (1..) are disjoint from the model's training seeds (100000..).
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "algo/features/face_measurements.h"
#include "algo/ssm/fit_shape_model.h"
#include "algo/stats/icc.h"
#include "algo/surface/compare_surfaces.h"
#include "sim/head_generator.h"
#include "storage/files/atomic_write.h"
#include "tools/pose_steps.h"
#include "tools/commands.h"
#include "tools/head_options.h"
#include "scan/model_files.h"
#include "scan/scan_json.h"
#include "scan/scan_trust.h"
#include "tools/pipeline_steps.h"

namespace fm::tools {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

struct StudyOptions {
  std::string out_csv, work = "landmark-study", model;
  int subjects = 20;
  std::uint32_t seed_base = 1;
  int frames = 150;
  bool json = false;
  HeadFinderOptions head;
};

int fail(const std::string& what, int status) {
  std::fprintf(stderr, "facemorph landmark-study: %s\n", what.c_str());
  return status;
}

constexpr const char* kMeasures[4] = {"morpho_e", "morpho_g", "annuli", "ab"};

std::array<double, 4> normalised(const FaceMeasurements& m) {
  return {m.morpho_e(), m.morpho_g(), m.annuli(), m.ab_normalised()};
}

struct Row {
  std::string text;
  std::array<double, 4> err_mm{};
  double ipd_err_mm = 0.0, norm_eye = 0.0, fit_ms = 0.0, after_ms = 0.0;
  bool measured = false;
  std::array<double, 4> truth{}, scan{}, scan_true_lm{};
  bool measured_true_lm = false;
};

Result<Row> run_subject(const StudyOptions& o, const ssm::ShapeModel& model, const pose::FaceModel* face, int i,
                        std::mt19937& rng) {
  std::uniform_real_distribution<double> fat_d(0.0, 1.0), size_d(0.9, 1.1);
  HeadChoice c;
  c.subject_seed = o.seed_base + static_cast<std::uint32_t>(i);
  c.sex = i % 2 == 0 ? "f" : "m";
  c.fat = fat_d(rng);
  c.size = size_d(rng);
  auto head = load_head(c);
  if (!head) return std::move(head).error();
  const fs::path dir = fs::path(o.work) / ("subject" + std::to_string(c.subject_seed));
  std::error_code ec;
  if (!fs::exists(dir / "INDEX.txt", ec)) {
    fs::remove_all(dir, ec);
    SimulationSpec spec;
    spec.acq.frames = o.frames;
    spec.acq.seed = c.subject_seed;
    auto w = write_simulated_recording(*head, spec, dir);
    if (!w) return std::move(w).error();
  }
  auto run = reconstruct_recording(dir, face);
  if (!run) return std::move(run).error();
  const auto t_fit = Clock::now();
  auto fit = ssm::fit_shape_model(model, run->mesh());
  const double fit_ms = ms_since(t_fit);
  if (!fit) return std::move(fit).error();
  const FaceLandmarks& truth = head->landmarks;
  const double d_true = (truth.left_eye - truth.right_eye).norm();
  auto cmp = compare_surfaces(run->mesh(), head->mesh, truth.nose_tip, 1.7 * d_true);
  if (!cmp) return std::move(cmp).error();
  auto to_true = [&](const Vec3& x) -> Vec3 { return cmp->R_ref_a * x + cmp->t_ref_a; };
  const FaceLandmarks& a = fit->on_target;
  Row r;
  r.err_mm = {(to_true(a.left_eye) - truth.left_eye).norm() * 1e3, (to_true(a.right_eye) - truth.right_eye).norm() * 1e3,
              (to_true(a.nose_tip) - truth.nose_tip).norm() * 1e3, (to_true(a.chin) - truth.chin).norm() * 1e3};
  const double d_auto = (a.left_eye - a.right_eye).norm();
  r.ipd_err_mm = (d_auto - d_true) * 1e3;
  r.norm_eye = std::max(r.err_mm[0], r.err_mm[1]) * 1e-3 / d_true;
  r.fit_ms = fit_ms;
  MeasurementParams p;
  FaceMeasurer true_m(head->mesh);
  auto mt = true_m.measure(truth, p);
  if (!mt) return make_error(mt.error().code, "true head: " + mt.error().message);
  const auto t_measure = Clock::now();
  FaceMeasurer scan_m(run->mesh());
  auto ms = scan_m.measure(a, p);
  const double measure_ms = ms_since(t_measure);
  r.after_ms = run->profile["poisson_ms"].get<double>() + run->profile["trim_ms"].get<double>() + fit_ms + measure_ms;
  r.truth = normalised(*mt);
  r.measured = ms.ok();
  if (ms) r.scan = normalised(*ms);
  // The reconstruction's own share of the disagreement: the true landmarks carried over to the
  // scan by the same rigid alignment (x_scan = R' (x_true - t)), as `demo` does.
  auto back = [&](const Vec3& x) -> Vec3 { return cmp->R_ref_a.transpose() * (x - cmp->t_ref_a); };
  auto mc = scan_m.measure({back(truth.left_eye), back(truth.right_eye), back(truth.nose_tip), back(truth.chin)}, p);
  r.measured_true_lm = mc.ok();
  if (mc) r.scan_true_lm = normalised(*mc);
  const auto doubts = scan::fit_doubts(*fit);
  char buf[1024];
  int n = std::snprintf(buf, sizeof buf, "%u,%s,%.4f,%.4f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.3f,%.5f,%.1f,%.1f,%.3f,%.3f,%d",
                        c.subject_seed, c.sex.c_str(), c.fat, c.size, r.err_mm[0], r.err_mm[1], r.err_mm[2], r.err_mm[3],
                        d_true * 1e3, d_auto * 1e3, r.ipd_err_mm, r.norm_eye, fit_ms, r.after_ms, fit->rms_m * 1e3,
                        fit->inlier_share, doubts.empty() ? 1 : 0);
  for (std::size_t k = 0; k < 4; ++k) {
    n += std::snprintf(buf + n, sizeof buf - static_cast<std::size_t>(n), ",%.6f,%s,%s", r.truth[k],
                       r.measured ? std::to_string(r.scan[k]).c_str() : "NA",
                       r.measured_true_lm ? std::to_string(r.scan_true_lm[k]).c_str() : "NA");
  }
  r.text = buf;
  return r;
}

int run_study(const StudyOptions& o) {
  auto model = scan::load_shape_model(o.model);
  auto face = head_finder_model(o.head);
  if (!face) return fail(face.error().message, kExitBadInput);
  if (!model) return fail(model.error().message, kExitBadInput);
  std::error_code ec;
  fs::create_directories(o.work, ec);
  if (ec) return fail("cannot create " + o.work + ": " + ec.message(), kExitBadInput);
  std::mt19937 rng(o.seed_base);
  std::string csv = "seed,sex,fat,size,err_left_eye_mm,err_right_eye_mm,err_nose_tip_mm,err_chin_mm,ipd_true_mm,"
                    "ipd_scan_mm,ipd_err_mm,norm_eye_err,fit_ms,after_last_frame_ms,fit_rms_mm,inlier_share,trusted";
  for (const char* m : kMeasures) csv += std::string(",") + m + "_true," + m + "_scan," + m + "_scan_truelm";
  csv += "\n";
  std::vector<Row> rows;
  for (int i = 0; i < o.subjects; ++i) {
    auto r = run_subject(o, model->model, *face ? &**face : nullptr, i, rng);
    if (!r) return fail("subject " + std::to_string(o.seed_base + static_cast<std::uint32_t>(i)) + ": " + r.error().message, kExitInternal);
    csv += r->text + "\n";
    std::fprintf(stderr, "%s\n", r->text.c_str());
    rows.push_back(std::move(*r));
  }
  if (auto s = write_file_atomic(o.out_csv, csv); !s) return fail(s.error().message, kExitBadInput);
  nlohmann::ordered_json j;
  j["subjects"] = rows.size();
  const char* names[4] = {"left_eye", "right_eye", "nose_tip", "chin"};
  for (std::size_t k = 0; k < 4; ++k) {
    double sum = 0, mx = 0;
    for (const Row& r : rows) {
      sum += r.err_mm[k];
      mx = std::max(mx, r.err_mm[k]);
    }
    j["error_mm"][names[k]] = {{"mean", sum / static_cast<double>(rows.size())}, {"max", mx}};
  }
  double ipd_sum = 0, ipd_max = 0, ne_sum = 0, ne_max = 0, fit_max = 0, after_max = 0;
  for (const Row& r : rows) {
    ipd_sum += std::abs(r.ipd_err_mm);
    ipd_max = std::max(ipd_max, std::abs(r.ipd_err_mm));
    ne_sum += r.norm_eye;
    ne_max = std::max(ne_max, r.norm_eye);
    fit_max = std::max(fit_max, r.fit_ms);
    after_max = std::max(after_max, r.after_ms);
  }
  const auto n = static_cast<double>(rows.size());
  j["ipd_abs_error_mm"] = {{"mean", ipd_sum / n}, {"max", ipd_max}};
  j["normalised_eye_error"] = {{"mean", ne_sum / n}, {"max", ne_max}};
  j["fit_ms_max"] = fit_max;
  j["after_last_frame_ms_max"] = after_max;
  // ICC(2,1): scan (automatic landmarks) vs truth, and scan with the true landmarks vs truth.
  for (int variant = 0; variant < 2; ++variant) {
    const char* key = variant == 0 ? "icc2_1" : "icc2_1_scan_with_true_landmarks";
    for (std::size_t k = 0; k < 4; ++k) {
      std::vector<std::array<double, 2>> pairs;
      for (const Row& r : rows) {
        if (variant == 0 && r.measured) pairs.push_back({r.truth[k], r.scan[k]});
        if (variant == 1 && r.measured_true_lm) pairs.push_back({r.truth[k], r.scan_true_lm[k]});
      }
      Eigen::MatrixXd m(static_cast<Eigen::Index>(pairs.size()), 2);
      for (std::size_t i = 0; i < pairs.size(); ++i) m.row(static_cast<Eigen::Index>(i)) << pairs[i][0], pairs[i][1];
      auto r = stats::icc(m);
      if (r) {
        const auto& f = (*r)[stats::IccType::kIcc2];
        j[key][kMeasures[k]] = {{"n", pairs.size()}, {"icc", f.value}, {"lower", f.lower}, {"upper", f.upper}};
      } else {
        j[key][kMeasures[k]] = {{"n", pairs.size()}, {"error", r.error().message}};
      }
    }
  }
  std::printf("%s\n", j.dump(2).c_str());
  return kExitOk;
}

}  // namespace

void add_landmark_study_command(CLI::App& app, Runner& chosen) {
  auto o = std::make_shared<StudyOptions>();
  CLI::App* sub = app.add_subcommand("landmark-study", "automatic landmarks and scan measurements against the truth on simulated subjects");
  sub->add_option("--out-csv", o->out_csv, "one row per subject")->required();
  sub->add_option("--subjects", o->subjects, "number of subjects")->check(CLI::Range(2, 1000))->capture_default_str();
  sub->add_option("--seed-base", o->seed_base, "identity seed of the first subject")->capture_default_str();
  sub->add_option("--work", o->work, "recordings are written (and reused) here")->capture_default_str();
  sub->add_option("--frames", o->frames, "frames per recording")->check(CLI::Range(10, 600))->capture_default_str();
  sub->add_option("--model", o->model, "shape model file");
  add_head_finder_options(*sub, o->head);
  sub->callback([o, &chosen] { chosen = [o] { return run_study(*o); }; });
}

}  // namespace fm::tools
