// facemorph ssm-build --out FILE [--count N --seed-base S --modes K --cell-mm C]
// facemorph ssm-build --out FILE --meshes DIR --landmarks L.json [--modes K --cell-mm C]
// facemorph landmarks --mesh M.ply --out L.json [--json] [--model FILE]
//
// ssm-build: the face shape model from a training set in correspondence. By default generator
// heads (fixed topology): identity seeds seed-base .. seed-base+N-1, sex alternating (even
// index female), fat uniform in [0, 1] and size uniform in [0.9, 1.1] drawn from
// std::mt19937(seed-base). Or a user's set: every *.ply in DIR (sorted by name, same vertex
// count), with L.json the landmarks on the FIRST mesh, carried to the others by their
// barycentric coordinates on it.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "algo/features/face_measurements.h"
#include "algo/mesh/closest_point.h"
#include "algo/ssm/fit_shape_model.h"
#include "sim/head_generator.h"
#include "storage/files/landmarks_json.h"
#include "storage/files/ply.h"
#include "storage/files/shape_model_file.h"
#include "tools/commands.h"
#include "scan/model_files.h"
#include "scan/scan_json.h"
#include "scan/scan_trust.h"

namespace fm::tools {
namespace ssm_command {  // this command's own names (fm_tools_lib is a unity build)
namespace {

namespace fs = std::filesystem;

struct BuildOptions {
  std::string out, meshes_dir, landmarks_path;
  int count = 80;
  std::uint32_t seed_base = 100000;
  int modes = 30;
  double cell_mm = 4.0;
  double region_factor = 1.6;
};

int fail(const char* cmd, const std::string& what, int status) {
  std::fprintf(stderr, "facemorph %s: %s\n", cmd, what.c_str());
  return status;
}

// The user's set: PLYs of one topology; landmarks given on the first one.
Result<std::vector<Eigen::VectorXd>> user_samples(const BuildOptions& o, const ssm::ShapeModelParams& p,
                                                  std::vector<VertexId>& region) {
  std::vector<fs::path> files;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(o.meshes_dir, ec)) {
    if (e.path().extension() == ".ply") files.push_back(e.path());
  }
  if (ec) return make_error(ErrorCode::kIo, "cannot list " + o.meshes_dir + ": " + ec.message());
  std::sort(files.begin(), files.end());
  if (files.size() < 3) return make_error(ErrorCode::kInvalidArgument, o.meshes_dir + " holds fewer than 3 PLY meshes");
  auto lm = read_landmarks_json(o.landmarks_path);
  if (!lm) return std::move(lm).error();
  auto first = read_ply(files[0]);
  if (!first) return std::move(first).error();
  if (first->faces.empty()) return make_error(ErrorCode::kInvalidArgument, files[0].string() + " has no faces");
  auto snapped = snap_landmarks(*first, *lm, 0.005);
  if (!snapped) return make_error(snapped.error().code, files[0].string() + ": " + snapped.error().message);
  region = ssm::select_model_region(*first, snapped->on_surface, p);
  std::vector<Eigen::VectorXd> samples;
  for (const fs::path& f : files) {
    auto mesh = read_ply(f);
    if (!mesh) return std::move(mesh).error();
    if (mesh->num_vertices() != first->num_vertices() || mesh->faces != first->faces) {
      return make_error(ErrorCode::kInvalidArgument, f.string() + " is not in correspondence with " + files[0].string() +
                                                         " (vertex count or faces differ)");
    }
    std::array<Vec3, 4> l{};
    for (std::size_t j = 0; j < 4; ++j) l[j] = surface_position(*mesh, snapped->where[j]);
    samples.push_back(ssm::sample_vector(region, *mesh, {l[0], l[1], l[2], l[3]}));
  }
  return samples;
}

std::vector<Eigen::VectorXd> generator_samples(const BuildOptions& o, const ssm::ShapeModelParams& p,
                                               std::vector<VertexId>& region) {
  std::mt19937 rng(o.seed_base);
  std::uniform_real_distribution<double> fat(0.0, 1.0), size(0.9, 1.1);
  std::vector<Eigen::VectorXd> samples;
  for (int i = 0; i < o.count; ++i) {
    sim::HeadParams hp;
    hp.identity_seed = o.seed_base + static_cast<std::uint32_t>(i);
    hp.sex = i % 2 == 0 ? sim::Sex::kFemale : sim::Sex::kMale;
    hp.fat = fat(rng);
    hp.size = size(rng);
    const sim::GeneratedHead h = sim::generate_head(hp);
    if (i == 0) region = ssm::select_model_region(h.mesh, h.landmarks, p);
    samples.push_back(ssm::sample_vector(region, h.mesh, h.landmarks));
  }
  return samples;
}

int run_build(const BuildOptions& o) {
  ssm::ShapeModelParams p;
  p.max_modes = o.modes;
  p.subsample_cell_m = o.cell_mm * 1e-3;
  p.region_radius_factor = o.region_factor;
  std::vector<VertexId> region;
  std::vector<Eigen::VectorXd> samples;
  if (!o.meshes_dir.empty()) {
    auto s = user_samples(o, p, region);
    if (!s) return fail("ssm-build", s.error().message, kExitBadInput);
    samples = std::move(*s);
  } else {
    samples = generator_samples(o, p, region);
  }
  auto model = ssm::build_shape_model_from_samples(std::move(region), samples, p);
  if (!model) return fail("ssm-build", model.error().message, kExitBadInput);
  if (auto s = write_shape_model(o.out, *model); !s) return fail("ssm-build", s.error().message, kExitBadInput);
  double total = 0.0;
  for (Eigen::Index k = 0; k < model->variances.size(); ++k) total += model->variances[k];
  std::printf("facemorph ssm-build: %d training shapes, %d points (+4 landmarks), %d modes (mode 1: %.2f mm, "
              "all kept modes: %.2f mm rms per point) -> %s\n",
              model->training_count, model->num_surface_points, model->num_modes(), std::sqrt(model->variances[0] / model->num_points()) * 1e3,
              std::sqrt(total / model->num_points()) * 1e3, o.out.c_str());
  return kExitOk;
}

struct LandmarksOptions {
  std::string mesh, out, model;
  bool json = false;
};

int run_landmarks(const LandmarksOptions& o) {
  auto mesh = read_ply(o.mesh);
  if (!mesh) return fail("landmarks", mesh.error().message, kExitBadInput);
  if (mesh->faces.empty()) return fail("landmarks", "ply: " + o.mesh + " has no faces", kExitBadInput);
  auto model = scan::load_shape_model(o.model);
  if (!model) return fail("landmarks", model.error().message, kExitBadInput);
  auto fit = scan::fit_landmarks(model->model, *mesh);
  if (!fit) return fail("landmarks", fit.error().message, kExitNotMeasurable);
  const auto doubts = scan::fit_doubts(*fit);
  if (!doubts.empty()) {
    std::string why;
    for (const auto& d : doubts) why += (why.empty() ? "" : "; ") + d;
    if (o.json) {
      nlohmann::ordered_json j;
      j["trusted"] = false;
      j["reasons"] = doubts;
      j["fit"] = scan::fit_to_json(*fit);
      std::printf("%s\n", j.dump(2).c_str());
    }
    return fail("landmarks", "the landmarks cannot be trusted: " + why, kExitNotMeasurable);
  }
  if (auto s = write_landmarks_json(o.out, fit->on_target); !s) return fail("landmarks", s.error().message, kExitBadInput);
  if (o.json) {
    nlohmann::ordered_json j;
    j["trusted"] = true;
    j["landmarks"] = scan::landmarks_to_json_object(fit->on_target);
    j["d_eye_mm"] = (fit->on_target.left_eye - fit->on_target.right_eye).norm() * 1e3;
    j["fit"] = scan::fit_to_json(*fit);
    j["model"] = model->path;
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    std::printf("facemorph landmarks: fit rms %.2f mm, %.0f %% inliers, D_eye %.2f mm -> %s\n", fit->rms_m * 1e3,
                100 * fit->inlier_share, (fit->on_target.left_eye - fit->on_target.right_eye).norm() * 1e3, o.out.c_str());
  }
  return kExitOk;
}

}  // namespace
}  // namespace ssm_command

void add_ssm_build_command(CLI::App& app, Runner& chosen) {
  using namespace ssm_command;
  auto o = std::make_shared<BuildOptions>();
  CLI::App* sub = app.add_subcommand("ssm-build", "build the face shape model (PCA) from meshes in correspondence");
  sub->add_option("--out", o->out, "model file to write")->required();
  sub->add_option("--count", o->count, "generator heads in the training set")->check(CLI::Range(3, 2000))->capture_default_str();
  sub->add_option("--seed-base", o->seed_base, "identity seed of the first training head")->capture_default_str();
  sub->add_option("--modes", o->modes, "maximum number of modes")->check(CLI::Range(1, 500))->capture_default_str();
  sub->add_option("--cell-mm", o->cell_mm, "one model point per cube of this size")->check(CLI::Range(1.0, 20.0))->capture_default_str();
  sub->add_option("--region-factor", o->region_factor, "model region: within this x D_eye of the nose tip")
      ->check(CLI::Range(0.5, 4.0))->capture_default_str();
  auto* dir = sub->add_option("--meshes", o->meshes_dir, "directory of PLY meshes of one topology (instead of generator heads)");
  auto* lm = sub->add_option("--landmarks", o->landmarks_path, "landmarks JSON on the first mesh of --meshes (by name)");
  dir->needs(lm);
  lm->needs(dir);
  sub->callback([o, &chosen] { chosen = [o] { return run_build(*o); }; });
}

void add_landmarks_command(CLI::App& app, Runner& chosen) {
  using namespace ssm_command;
  auto o = std::make_shared<LandmarksOptions>();
  CLI::App* sub = app.add_subcommand("landmarks", "place the four landmarks on a face mesh (shape model fit)");
  sub->add_option("--mesh", o->mesh, "face mesh, PLY in metres, +y up, +z out of the face")->required();
  sub->add_option("--out", o->out, "landmarks JSON to write")->required();
  sub->add_option("--model", o->model, std::string("shape model file (default: $") + scan::kShapeModelEnv + ", then next to the binary)");
  sub->add_flag("--json", o->json, "print one JSON object");
  sub->callback([o, &chosen] { chosen = [o] { return run_landmarks(*o); }; });
}

}  // namespace fm::tools
