// facemorph compare --mesh A.ply --reference B.ply [--landmarks L.json] [--radius-factor 1.7] [--json]
// Rigid ICP of A onto B, then distances from A's vertices to B within radius-factor x D_eye of
// B's nose tip, and the completeness (share of B's region within 3 mm of A).
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "algo/surface/compare_surfaces.h"
#include "storage/files/landmarks_json.h"
#include "storage/files/ply.h"
#include "tools/commands.h"

namespace fm::tools {
namespace compare_command {  // this command's own names (fm_tools_lib is a unity build)
namespace {

constexpr double kTypicalIpdM = 0.063;  // without landmarks: a typical adult D_eye

struct CompareOptions {
  std::string mesh, reference, landmarks;
  double radius_factor = 1.7;
  bool json = false;
};

int fail(const std::string& what) {
  std::fprintf(stderr, "facemorph compare: %s\n", what.c_str());
  return kExitBadInput;
}

int run_compare(const CompareOptions& o) {
  auto a = read_ply(o.mesh);
  if (!a) return fail(a.error().message);
  auto b = read_ply(o.reference);
  if (!b) return fail(b.error().message);
  if (a->faces.empty() || b->faces.empty()) return fail("both meshes need faces");
  Vec3 nose = b->vertices[0];
  double d_eye = kTypicalIpdM;
  if (!o.landmarks.empty()) {
    auto lm = read_landmarks_json(o.landmarks);
    if (!lm) return fail(lm.error().message);
    nose = lm->nose_tip;
    d_eye = (lm->left_eye - lm->right_eye).norm();
  } else {
    for (const Vec3& v : b->vertices) nose = v.z() > nose.z() ? v : nose;  // the most anterior point
  }
  auto c = compare_surfaces(*a, *b, nose, o.radius_factor * d_eye);
  if (!c) {
    std::fprintf(stderr, "facemorph compare: %s\n", c.error().message.c_str());
    return kExitNotMeasurable;
  }
  const double angle_deg = Eigen::AngleAxisd(c->R_ref_a).angle() * 180.0 / M_PI;
  if (o.json) {
    nlohmann::ordered_json j;
    j["radius_mm"] = o.radius_factor * d_eye * 1e3;
    j["vertices_compared"] = c->distance.count;
    j["mean_mm"] = c->distance.mean * 1e3;
    j["sd_mm"] = c->distance.sd * 1e3;
    j["median_mm"] = c->distance.median * 1e3;
    j["p95_mm"] = c->distance.p95 * 1e3;
    j["max_mm"] = c->distance.max * 1e3;
    j["signed_mean_mm"] = c->signed_mean_m * 1e3;
    j["completeness"] = c->completeness;
    const Eigen::Matrix3d& R = c->R_ref_a;
    j["icp"] = {{"iterations", c->icp_iterations}, {"rms_mm", c->icp_rms_m * 1e3}, {"rotation_deg", angle_deg},
                {"translation_mm", c->t_ref_a.norm() * 1e3},
                // x_reference = R x_mesh + t (metres): to carry points between the two frames
                {"R", {{R(0, 0), R(0, 1), R(0, 2)}, {R(1, 0), R(1, 1), R(1, 2)}, {R(2, 0), R(2, 1), R(2, 2)}}},
                {"t_m", {c->t_ref_a.x(), c->t_ref_a.y(), c->t_ref_a.z()}}};
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    std::printf("within %.1f mm of the nose tip: mean %.3f mm, sd %.3f, median %.3f, p95 %.3f, max %.3f (%lld vertices); "
                "completeness %.1f %%; alignment %.2f deg, %.1f mm\n",
                o.radius_factor * d_eye * 1e3, c->distance.mean * 1e3, c->distance.sd * 1e3, c->distance.median * 1e3,
                c->distance.p95 * 1e3, c->distance.max * 1e3, static_cast<long long>(c->distance.count),
                100 * c->completeness, angle_deg, c->t_ref_a.norm() * 1e3);
  }
  return kExitOk;
}

}  // namespace
}  // namespace compare_command

void add_compare_command(CLI::App& app, Runner& chosen) {
  using namespace compare_command;
  auto o = std::make_shared<CompareOptions>();
  CLI::App* sub = app.add_subcommand("compare", "surface distance of a mesh to a reference mesh");
  sub->add_option("--mesh", o->mesh, "mesh to assess (PLY)")->required();
  sub->add_option("--reference", o->reference, "reference mesh (PLY)")->required();
  sub->add_option("--landmarks", o->landmarks, "reference landmarks (nose tip and D_eye); else the most anterior point and 63 mm");
  sub->add_option("--radius-factor", o->radius_factor, "region radius / D_eye")->check(CLI::Range(0.1, 5.0))->capture_default_str();
  sub->add_flag("--json", o->json, "print one JSON object");
  sub->callback([o, &chosen] { chosen = [o] { return run_compare(*o); }; });
}

}  // namespace fm::tools
