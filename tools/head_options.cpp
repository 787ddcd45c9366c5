#include "tools/head_options.h"

#include <cstdio>

#include "algo/mesh/mesh_checks.h"
#include "sim/head_generator.h"
#include "storage/files/landmarks_json.h"
#include "storage/files/ply.h"

namespace fm::tools {

void add_head_options(CLI::App& sub, HeadChoice& c) {
  auto* seed = sub.add_option("--subject-seed", c.subject_seed, "identity of the generated head")->capture_default_str();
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
