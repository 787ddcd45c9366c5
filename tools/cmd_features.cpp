// facemorph features --mesh M.ply --landmarks L.json [--geodesic exact|dijkstra] [--json]
#include <cstdio>
#include <map>
#include <memory>
#include <string>

#include "algo/mesh/mesh_checks.h"
#include "storage/files/landmarks_json.h"
#include "storage/files/ply.h"
#include "tools/commands.h"
#include "tools/measurement_report.h"

namespace fm::tools {
namespace features_command {  // this command's own names (fm_tools_lib is a unity build)
namespace {

struct FeaturesOptions {
  std::string mesh_path, landmarks_path;
  GeodesicMethod geodesic = GeodesicMethod::kExact;
  MeasurementParams params;
  bool json = false;
};

int fail(const std::string& what, int status) {
  std::fprintf(stderr, "facemorph features: %s\n", what.c_str());
  return status;
}

int run_features(const FeaturesOptions& o) {
  auto mesh = read_ply(o.mesh_path);
  if (!mesh) return fail(mesh.error().message, kExitBadInput);
  if (mesh->faces.empty()) return fail("ply: " + o.mesh_path + " has no faces", kExitBadInput);
  auto landmarks = read_landmarks_json(o.landmarks_path);
  if (!landmarks) return fail(landmarks.error().message, kExitBadInput);
  MeasurementParams p = o.params;
  p.geodesic = o.geodesic;
  FaceMeasurer measurer(*mesh);
  const MeshReport report = check_mesh(*mesh, measurer.topology());
  if (!report.is_manifold()) {
    return fail("mesh is not manifold, geodesics are undefined: " + report.summary(), kExitBadInput);
  }
  auto m = measurer.measure(*landmarks, p);
  if (!m) return fail(m.error().message, exit_status_for(m.error()));
  if (o.json) {
    auto j = measurements_to_json(*m, p);
    j["mesh"] = {{"vertices", report.num_vertices},
                 {"faces", report.num_faces},
                 {"boundary_loops", report.boundary_loops},
                 {"components", report.components},
                 {"clean_face_mesh", report.is_clean_face_mesh()}};
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    std::printf("%s", measurements_to_text(*m).c_str());
    if (!report.is_clean_face_mesh()) std::printf("note: %s\n", report.summary().c_str());
  }
  return kExitOk;
}

}  // namespace
}  // namespace features_command

void add_features_command(CLI::App& app, Runner& chosen) {
  using namespace features_command;
  auto o = std::make_shared<FeaturesOptions>();
  CLI::App* sub = app.add_subcommand("features", "the four measurements on a mesh with its landmarks");
  sub->add_option("--mesh", o->mesh_path, "face mesh, PLY in metres")->required();
  sub->add_option("--landmarks", o->landmarks_path, "landmarks JSON (left_eye, right_eye, nose_tip, chin)")
      ->required();
  const std::map<std::string, GeodesicMethod> methods{{"exact", GeodesicMethod::kExact},
                                                      {"dijkstra", GeodesicMethod::kDijkstra}};
  sub->add_option("--geodesic", o->geodesic, "geodesic method: exact (default) or dijkstra (the paper's)")
      ->transform(CLI::CheckedTransformer(methods, CLI::ignore_case));
  sub->add_option("--lambda-nose", o->params.lambda_nose, "AB: nose sphere radius / D_eye")
      ->check(CLI::Range(0.1, 5.0));
  sub->add_option("--lambda-chin", o->params.lambda_chin, "AB: chin sphere radius / D_eye")
      ->check(CLI::Range(0.1, 5.0));
  sub->add_flag("--json", o->json, "print one JSON object");
  sub->callback([o, &chosen] { chosen = [o] { return run_features(*o); }; });
}

}  // namespace fm::tools
