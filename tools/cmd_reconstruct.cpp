// facemorph reconstruct DIR --out mesh.ply [--profile-json stats.json] [--frames-csv F] [--head-finder pose|roi] [--pose-model F]
// A recording (fakenect format) -> TSDF fusion with ICP tracking -> oriented points -> screened
// Poisson -> trimmed to the observed face and neck -> PLY (metres, head frame).
#include <cstdio>
#include <memory>
#include <string>

#include "storage/files/atomic_write.h"
#include "storage/files/ply.h"
#include "tools/commands.h"
#include "tools/pipeline_steps.h"
#include "tools/pose_steps.h"

namespace fm::tools {
namespace reconstruct_command {  // this command's own names (fm_tools_lib is a unity build)
namespace {

struct ReconstructOptions {
  std::string dir, out, profile_json, frames_csv;
  HeadFinderOptions head;
  RecordingOptions recording;
};

int fail(const std::string& what, int status) {
  std::fprintf(stderr, "facemorph reconstruct: %s\n", what.c_str());
  return status;
}

int run_reconstruct(const ReconstructOptions& o) {
  auto model = head_finder_model(o.head);
  if (!model) return fail(model.error().message, kExitBadInput);
  auto replay = replay_options(o.recording);
  if (!replay) return fail(replay.error().message, kExitBadInput);
  std::string csv;
  auto run = reconstruct_recording(o.dir, *model ? &**model : nullptr, o.frames_csv.empty() ? nullptr : &csv, nullptr, *replay);
  // The per-frame states also when the mesh fails (they tell why); none if the recording did not open.
  if (!o.frames_csv.empty() && !csv.empty()) {
    if (auto s = write_file_atomic(o.frames_csv, csv); !s) return fail(s.error().message, kExitBadInput);
  }
  if (!run) return fail(run.error().message, reconstruction_exit_status(run.error()));
  if (auto s = write_ply(o.out, run->mesh()); !s) return fail(s.error().message, kExitBadInput);
  std::printf("facemorph reconstruct: %s -> %s\n", run->summary.c_str(), o.out.c_str());
  if (o.profile_json.empty()) return kExitOk;
  if (auto s = write_file_atomic(o.profile_json, run->profile.dump(2) + "\n"); !s) return fail(s.error().message, kExitBadInput);
  return kExitOk;
}

}  // namespace
}  // namespace reconstruct_command

void add_reconstruct_command(CLI::App& app, Runner& chosen) {
  using namespace reconstruct_command;
  auto o = std::make_shared<ReconstructOptions>();
  CLI::App* sub = app.add_subcommand("reconstruct", "face and neck mesh from a depth recording");
  sub->add_option("dir", o->dir, "recording directory (fakenect format; our facemorph.json sidecar is optional)")->required();
  sub->add_option("--out", o->out, "output mesh (PLY, metres, head frame)")->required();
  sub->add_option("--profile-json", o->profile_json, "write frame counts, stage timings and peak memory");
  sub->add_option("--frames-csv", o->frames_csv, "write per-frame states (head found, trusted, fused, tracking quality, re-seeded)");
  add_head_finder_options(*sub, o->head);
  add_recording_options(*sub, o->recording);
  sub->callback([o, &chosen] { chosen = [o] { return run_reconstruct(*o); }; });
}

}  // namespace fm::tools
