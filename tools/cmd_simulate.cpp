// facemorph simulate --out DIR [--subject-seed N --sex f|m --fat F | --head H.ply --landmarks L.json]
//   [--frames 150] [--yaw-deg 40] [--distance-m 0.8] [--noise kinect1|none]
//   [--background wall|none] [--seed S] [--preview-png P.png]
// Writes a fakenect recording of the acquisition protocol with its ground truth.
#include <cstdio>
#include <memory>
#include <string>

#include "tools/commands.h"
#include "tools/head_options.h"
#include "tools/pipeline_steps.h"

namespace fm::tools {
namespace {

struct SimulateOptions {
  std::string out_dir;
  HeadChoice head;
  sim::AcquisitionParams acq;
  std::string noise = "kinect1";
  std::string background = "wall";
  std::string preview_png;
};

int fail(const std::string& what, int status) {
  std::fprintf(stderr, "facemorph simulate: %s\n", what.c_str());
  return status;
}

int run_simulate(const SimulateOptions& o) {
  auto head = load_head(o.head);
  if (!head) return fail(head.error().message, kExitBadInput);
  SimulationSpec spec;
  spec.acq = o.acq;
  spec.noise = o.noise;
  spec.background = o.background;
  spec.preview_png = o.preview_png;
  auto frames = write_simulated_recording(*head, spec, o.out_dir);
  if (!frames) return fail(frames.error().message, kExitBadInput);
  std::printf("facemorph simulate: %d frames of %s written to %s\n", *frames, head->description.c_str(), o.out_dir.c_str());
  return kExitOk;
}

}  // namespace

void add_simulate_command(CLI::App& app, Runner& chosen) {
  auto o = std::make_shared<SimulateOptions>();
  CLI::App* sub = app.add_subcommand("simulate", "simulated Kinect v1 recording of the acquisition protocol");
  sub->add_option("--out", o->out_dir, "recording directory (fakenect format)")->required();
  add_head_options(*sub, o->head);
  sub->add_option("--frames", o->acq.frames, "frames at 30 Hz")->check(CLI::Range(1, 100000))->capture_default_str();
  sub->add_option("--yaw-deg", o->acq.yaw_deg, "turn amplitude each side")->check(CLI::Range(0.0, 90.0))->capture_default_str();
  sub->add_option("--distance-m", o->acq.distance_m, "sensor to nose tip")->check(CLI::Range(0.4, 3.5))->capture_default_str();
  sub->add_option("--noise", o->noise, "kinect1 or none")->check(CLI::IsMember({"kinect1", "none"}))->capture_default_str();
  sub->add_option("--background", o->background, "wall or none")->check(CLI::IsMember({"wall", "none"}))->capture_default_str();
  sub->add_option("--seed", o->acq.seed, "noise seed")->capture_default_str();
  sub->add_option("--start-phase", o->acq.start_phase, "where in the left-right turn the session starts (0..1)")
      ->check(CLI::Range(-1.0, 1.0))
      ->capture_default_str();
  sub->add_option("--preview-png", o->preview_png, "write the first depth frame as a PNG");
  sub->callback([o, &chosen] { chosen = [o] { return run_simulate(*o); }; });
}

}  // namespace fm::tools
