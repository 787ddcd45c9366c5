// facemorph pose DIR [--json] [--profile-json F] [--model FILE]
// A recording -> head pose + Kalman filter + face/neck segmentation per frame; with ground
// truth, the errors against it (docs/pose.md).
#include <cstdio>
#include <memory>
#include <string>

#include "storage/files/atomic_write.h"
#include "tools/commands.h"
#include "tools/landmark_steps.h"
#include "tools/pose_steps.h"

namespace fm::tools {
namespace {

struct PoseOptions {
  std::string dir, profile_json, model;
  bool json = false;
};

int fail(const std::string& what, int status) {
  std::fprintf(stderr, "facemorph pose: %s\n", what.c_str());
  return status;
}

int run_pose(const PoseOptions& o) {
  auto ssm = load_shape_model(o.model);
  if (!ssm) return fail(ssm.error().message, kExitBadInput);
  auto model = face_model_from_ssm(ssm->model);
  if (!model) return fail(model.error().message, kExitBadInput);
  auto run = run_pose_recording(o.dir, *model);
  if (!run) return fail(run.error().message, kExitBadInput);
  if (o.json) {
    std::printf("%s\n", run->report.dump(2).c_str());
  } else {
    std::printf("facemorph pose: %s\n", run->summary.c_str());
  }
  if (!o.profile_json.empty()) {
    if (auto s = write_file_atomic(o.profile_json, run->report.dump(2) + "\n"); !s) return fail(s.error().message, kExitBadInput);
  }
  return kExitOk;
}

}  // namespace

void add_pose_command(CLI::App& app, Runner& chosen) {
  auto o = std::make_shared<PoseOptions>();
  CLI::App* sub = app.add_subcommand("pose", "head pose, Kalman filter and face segmentation over a recording");
  sub->add_option("dir", o->dir, "recording directory (fakenect format with facemorph.json)")->required();
  sub->add_flag("--json", o->json, "print the report as JSON");
  sub->add_option("--profile-json", o->profile_json, "write the report (errors, rates, timings) as JSON");
  sub->add_option("--model", o->model, "face shape model whose mean is the generic face (default: face_model.fmssm)");
  sub->callback([o, &chosen] { chosen = [o] { return run_pose(*o); }; });
}

}  // namespace fm::tools
