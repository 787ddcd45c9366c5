#include "tools/head_options.h"

#include <cstdio>

#include <CLI/CLI.hpp>

#include "algo/mesh/mesh_checks.h"
#include "sim/foreign_head.h"
#include "sim/head_generator.h"
#include "storage/files/landmarks_json.h"
#include "storage/files/ply.h"

namespace fm::tools {

void add_sensor_error_options(CLI::App& sub, sim::SensorErrors& e) {
  sub.add_option("--focal-error", e.focal_error, "the simulated unit's true focal lengths are (1 + F) x the declared ones")
      ->check(CLI::Range(-0.1, 0.1))
      ->capture_default_str();
  sub.add_option("--depth-distortion-mm", e.distortion_mm_at_1m, "radial depth bias at the image corner at 1 m (mm, + farther)")
      ->check(CLI::Range(-20.0, 20.0))
      ->capture_default_str();
  sub.add_option("--banding-raw", e.banding_raw, "vertical bands: disparity offset amplitude in raw units (1/8 px)")
      ->check(CLI::Range(0.0, 4.0))
      ->capture_default_str();
  sub.add_option("--banding-period-px", e.banding_period_px, "period of the vertical bands")->check(CLI::Range(2.0, 640.0))->capture_default_str();
  sub.add_option("--noise-correlation", e.noise_correlation, "share of the axial noise variance fixed per pixel, frame after frame")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  sub.add_option("--unit-seed", e.unit_seed, "the simulated unit (its fixed noise pattern, the bands' phase)")->capture_default_str();
}

void add_head_options(CLI::App& sub, HeadChoice& c) {
  auto* seed = sub.add_option("--subject-seed", c.subject_seed, "identity of the generated head")->capture_default_str();
  sub.add_option("--family", c.family, "generator: ours (sim/head_generator, the models' training family) or foreign "
                                       "(sim/foreign_head, never trained on)")
      ->check(CLI::IsMember({"ours", "foreign"}))
      ->capture_default_str();
  sub.add_option("--sex", c.sex, "f or m")->check(CLI::IsMember({"f", "m"}))->capture_default_str();
  sub.add_option("--fat", c.fat, "adiposity 0..1")->check(CLI::Range(0.0, 1.0))->capture_default_str();
  sub.add_option("--size", c.size, "overall scale 0.8..1.2")->check(CLI::Range(0.8, 1.2))->capture_default_str();
  auto* head = sub.add_option("--head", c.head_path, "bring your own head mesh (PLY, metres, +y up, +z out of the face)");
  auto* lm = sub.add_option("--landmarks", c.landmarks_path, "landmarks JSON of --head");
  head->needs(lm);
  lm->needs(head);
  head->excludes(seed);
}

Result<HeadModel> load_head(const HeadChoice& c) {
  HeadModel out;
  if (!c.head_path.empty()) {
    auto mesh = read_ply(c.head_path);
    if (!mesh) return std::move(mesh).error();
    if (mesh->faces.empty()) return make_error(ErrorCode::kInvalidArgument, "ply: " + c.head_path + " has no faces");
    auto lm = read_landmarks_json(c.landmarks_path);
    if (!lm) return std::move(lm).error();
    out.mesh = std::move(*mesh);
    out.landmarks = *lm;
    out.description = "head " + c.head_path;
    return out;
  }
  if (c.family == "foreign") {
    sim::ForeignHeadParams fp;
    fp.seed = c.subject_seed;
    fp.male = c.sex == "m";
    fp.fat = c.fat;
    fp.size = c.size;
    sim::ForeignHead h = sim::generate_foreign_head(fp);
    out.mesh = std::move(h.mesh);
    out.landmarks = h.landmarks;
    out.extras.worn = std::move(h.glasses);
    if (h.identity.beard != sim::Beard::kNone) out.extras.hair_face = std::move(h.beard_face);
    static constexpr const char* kNose[] = {"straight", "hooked", "snub", "broad"};
    static constexpr const char* kChin[] = {"average", "receding", "prominent"};
    static constexpr const char* kEyes[] = {"average", "deep-set", "prominent"};
    static constexpr const char* kBeard[] = {"none", "full", "goatee"};
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "foreign head (seed %u, %s, fat %.2f, size %.2f, cell %.2f mm; nose %s, chin %s, eyes %s%s, beard %s%s)",
                  c.subject_seed, c.sex.c_str(), c.fat, c.size, h.cell_m * 1e3, kNose[static_cast<int>(h.identity.nose)],
                  kChin[static_cast<int>(h.identity.chin)], kEyes[static_cast<int>(h.identity.eyes)],
                  h.identity.epicanthic_fold ? ", epicanthic fold" : "", kBeard[static_cast<int>(h.identity.beard)],
                  h.identity.glasses ? ", glasses" : "");
    out.description = buf;
    return out;
  }
  sim::HeadParams p;
  p.sex = c.sex == "m" ? sim::Sex::kMale : sim::Sex::kFemale;
  p.identity_seed = c.subject_seed;
  p.fat = c.fat;
  p.size = c.size;
  sim::GeneratedHead h = sim::generate_head(p);
  out.mesh = std::move(h.mesh);
  out.landmarks = h.landmarks;
  char buf[128];
  std::snprintf(buf, sizeof buf, "generated head (seed %u, %s, fat %.2f, size %.2f)", c.subject_seed, c.sex.c_str(),
                c.fat, c.size);
  out.description = buf;
  return out;
}

}  // namespace fm::tools
