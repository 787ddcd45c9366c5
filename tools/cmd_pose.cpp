// facemorph pose DIR [--json] [--profile-json F] [--model FILE.fmhm | --ssm-model FILE.fmssm]
// A recording -> head pose + Kalman filter + face/neck segmentation per frame; with ground
// truth, the errors against it (docs/pose.md).
#include <cstdio>
#include <memory>
#include <string>

#include "storage/files/atomic_write.h"
#include "tools/commands.h"
#include "scan/model_files.h"
#include "tools/pipeline_steps.h"
#include "tools/pose_steps.h"

namespace fm::tools {
namespace pose_command {  // this command's own names (fm_tools_lib is a unity build)
namespace {

struct PoseOptions {
  std::string dir, profile_json, model, ssm_model, frames_csv;
  bool json = false;
  RecordingOptions recording;
};

int fail(const std::string& what, int status) {
  std::fprintf(stderr, "facemorph pose: %s\n", what.c_str());
  return status;
}

int run_pose(const PoseOptions& o) {
  Result<pose::FaceModel> model = make_error(ErrorCode::kNotFound, "no model");
  if (!o.ssm_model.empty()) {
    auto ssm = scan::load_shape_model(o.ssm_model);
    if (!ssm) return fail(ssm.error().message, kExitBadInput);
    model = face_model_from_ssm(ssm->model);
  } else {
    auto face = scan::load_face_model(o.model);
    if (!face) return fail(face.error().message, kExitBadInput);
    model = std::move(face->model);
  }
  if (!model) return fail(model.error().message, kExitBadInput);
  auto replay = replay_options(o.recording);
  if (!replay) return fail(replay.error().message, kExitBadInput);
  std::string csv;
  auto run = run_pose_recording(o.dir, *model, o.frames_csv.empty() ? nullptr : &csv, *replay);
  if (!run) return fail(run.error().message, kExitBadInput);
  if (o.json) {
    std::printf("%s\n", run->report.dump(2).c_str());
  } else {
    std::printf("facemorph pose: %s\n", run->summary.c_str());
  }
  if (!o.frames_csv.empty()) {
    if (auto s = write_file_atomic(o.frames_csv, csv); !s) return fail(s.error().message, kExitBadInput);
  }
  if (!o.profile_json.empty()) {
    if (auto s = write_file_atomic(o.profile_json, run->report.dump(2) + "\n"); !s) return fail(s.error().message, kExitBadInput);
  }
  return kExitOk;
}

}  // namespace
}  // namespace pose_command

void add_pose_command(CLI::App& app, Runner& chosen) {
  using namespace pose_command;
  auto o = std::make_shared<PoseOptions>();
  CLI::App* sub = app.add_subcommand("pose", "head pose, Kalman filter and face segmentation over a recording");
  sub->add_option("dir", o->dir, "recording directory (fakenect format with facemorph.json)")->required();
  sub->add_flag("--json", o->json, "print the report as JSON");
  sub->add_option("--profile-json", o->profile_json, "write the report (errors, rates, timings) as JSON");
  sub->add_option("--model", o->model, "generic face model (.fmhm, facemorph pose-model-build; default head_model.fmhm)");
  sub->add_option("--frames-csv", o->frames_csv, "write per-frame results (found, state, trusted, fit quality, pose, mask size)");
  sub->add_option("--ssm-model", o->ssm_model, "use this face shape model's mean (.fmssm) as the generic face instead");
  add_recording_options(*sub, o->recording);
  sub->callback([o, &chosen] { chosen = [o] { return run_pose(*o); }; });
}

}  // namespace fm::tools
