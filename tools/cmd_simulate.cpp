// facemorph simulate --out DIR [--subject-seed N --sex f|m --fat F | --head H.ply --landmarks L.json]
//   [--frames 150] [--yaw-deg 40] [--distance-m 0.8] [--noise kinect1|none]
//   [--focal-error F] [--depth-distortion-mm A] [--banding-raw B] [--noise-correlation R] [--unit-seed U]
//   [--background wall|none] [--seed S] [--preview-png P.png]
//   [--scene clean|room] [--hand-frames A:B] [--turn-speed F] [--empty-frames N] [--labels]
//   [--depth-format raw11|mm]
// facemorph simulate --scene board --out DIR [--board-columns 5 --board-rows 4 --board-spacing-mm 100
//   --board-hole-mm 50] [--distance-m D] [--frames N] [sensor errors] [--format ...]: the
//   calibration board of `facemorph calibrate` instead of a head (groundtruth/board.json).
// Writes a fakenect recording of the acquisition protocol with its ground truth; with --labels
// or any clutter also groundtruth/labels/NNNN.pgm (sim::PixelLabel per pixel) and frames.csv.
// --depth-format mm: the frames in millimetres (as an OpenNI2 sensor gives them) instead of
// the Kinect's disparity.
#include <cstdio>
#include <memory>
#include <string>

#include "tools/commands.h"
#include "tools/head_options.h"
#include "tools/pipeline_steps.h"

namespace fm::tools {
namespace simulate_command {  // this command's own names (fm_tools_lib is a unity build)
namespace {

struct SimulateOptions {
  std::string out_dir;
  HeadChoice head;
  sim::AcquisitionParams acq;
  std::string noise = "kinect1";
  std::string background = "wall";
  std::string preview_png;
  std::string scene = "clean";
  std::string hand_frames;  // "A:B", empty = none (room: 60:70)
  bool labels = false;
  std::string format = "facemorph", groundtruth_out, depth_format = "raw11";
  bool accel = false;
  int rgb_every = 6;
  sim::SensorErrors errors;
  calib::BoardTarget board;  // --scene board
  double board_spacing_mm = 100.0, board_hole_mm = 50.0;
};

// "A:B" with 0 <= A <= B, else the one-line reason.
std::string parse_hand_frames(const std::string& text, int* first, int* last) {
  int a = -1, b = -1, used = 0;
  if (std::sscanf(text.c_str(), "%d:%d%n", &a, &b, &used) != 2 || used != static_cast<int>(text.size()) || a < 0 ||
      b < a) {
    return "--hand-frames: want A:B with 0 <= A <= B, got '" + text + "'";
  }
  if (first != nullptr) *first = a;
  if (last != nullptr) *last = b;
  return {};
}

int fail(const std::string& what, int status) {
  std::fprintf(stderr, "facemorph simulate: %s\n", what.c_str());
  return status;
}

// --scene board: the calibration board of `facemorph calibrate`, no head.
// The recording's spec as the options give it (the hand frames are parsed by the head's path).
SimulationSpec spec_of(const SimulateOptions& o) {
  SimulationSpec spec;
  spec.acq = o.acq;
  spec.scene = o.scene;
  spec.labels = o.labels;
  spec.noise = o.noise;
  spec.background = o.background;
  spec.preview_png = o.preview_png;
  spec.format = o.format;
  spec.accel = o.accel;
  spec.rgb_every = o.rgb_every;
  spec.groundtruth_dir = o.groundtruth_out;
  spec.depth_format = o.depth_format;
  spec.errors = o.errors;
  return spec;
}

int run_board(const SimulateOptions& o) {
  const SimulationSpec spec = spec_of(o);
  if (!o.hand_frames.empty()) return fail("--scene board: no hand", kExitBadInput);
  calib::BoardTarget target = o.board;
  target.spacing_m = o.board_spacing_mm * 1e-3;
  target.hole_diameter_m = o.board_hole_mm * 1e-3;
  if (target.hole_diameter_m >= 0.8 * target.spacing_m) return fail("--board-hole-mm must be below 0.8 x --board-spacing-mm", kExitBadInput);
  sim::BoardPose pose;
  pose.distance_m = o.acq.distance_m;
  auto frames = write_board_recording(spec, target, pose, o.out_dir);
  if (!frames) return fail(frames.error().message, kExitBadInput);
  std::printf("facemorph simulate: %d frames of a %d x %d hole board (%.0f mm spacing) at %.2f m written to %s\n", *frames,
              target.columns, target.rows, o.board_spacing_mm, pose.distance_m, o.out_dir.c_str());
  return kExitOk;
}

int run_simulate(const SimulateOptions& o) {
  if (o.scene == "board") return run_board(o);
  auto head = load_head(o.head);
  if (!head) return fail(head.error().message, kExitBadInput);
  SimulationSpec spec = spec_of(o);
  if (!o.hand_frames.empty()) {
    if (const std::string e = parse_hand_frames(o.hand_frames, &spec.acq.clutter.hand_first, &spec.acq.clutter.hand_last);
        !e.empty()) {
      return fail(e, kExitBadInput);
    }
  }
  auto frames = write_simulated_recording(*head, spec, o.out_dir);
  if (!frames) return fail(frames.error().message, kExitBadInput);
  std::printf("facemorph simulate: %d frames of %s written to %s\n", *frames, head->description.c_str(), o.out_dir.c_str());
  return kExitOk;
}

}  // namespace
}  // namespace simulate_command

void add_simulate_command(CLI::App& app, Runner& chosen) {
  using namespace simulate_command;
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
  add_sensor_error_options(*sub, o->errors);
  sub->add_option("--start-phase", o->acq.start_phase, "where in the left-right turn the session starts (0..1)")
      ->check(CLI::Range(-1.0, 1.0))
      ->capture_default_str();
  sub->add_option("--preview-png", o->preview_png, "write the first depth frame as a PNG");
  sub->add_option("--scene", o->scene,
                  "clean, or room: hair cap (seen poorly), chair back, a second person behind, the wall 2 m behind, "
                  "a hand over frames 60:70 unless --hand-frames says otherwise; room implies --labels; or board: the "
                  "calibration board of `facemorph calibrate` held still at --distance-m, a wall 0.6 m behind it, no head")
      ->check(CLI::IsMember({"clean", "room", "board"}))
      ->capture_default_str();
  sub->add_option("--hand-frames", o->hand_frames, "A:B: a hand passes 0.22 m in front of the face in frames A..B")
      ->check([](const std::string& s) { return parse_hand_frames(s, nullptr, nullptr); });
  sub->add_option("--turn-speed", o->acq.turn_speed, "left-right turns per session (faster turns, same amplitude)")
      ->check(CLI::Range(0.01, 50.0))
      ->capture_default_str();
  sub->add_option("--empty-frames", o->acq.clutter.empty_frames,
                  "the first N frames show nobody (the room stays; their poses.csv pose is the first real frame's)")
      ->check(CLI::Range(0, 100000))
      ->capture_default_str();
  sub->add_flag("--labels", o->labels,
                "write groundtruth/labels/NNNN.pgm (P5, per pixel 0 background, 1 face, 2 neck, 3 hair, 4 torso, "
                "5 other) and groundtruth/frames.csv (frame,head_visible,hand_visible); on with any clutter");
  sub->add_option("--format", o->format,
                  "facemorph (sidecar facemorph.json, ground truth in DIR/groundtruth) or fakenect-record (exactly what "
                  "libfreenect's fakenect-record writes: no sidecar, accelerometer dumps and RGB frames interleaved)")
      ->check(CLI::IsMember({"facemorph", "fakenect-record"}))
      ->capture_default_str();
  sub->add_flag("--accel", o->accel, "facemorph format: also write the accelerometer dumps (a-files) fakenect-record writes");
  sub->add_option("--rgb-every", o->rgb_every, "fakenect-record: an RGB frame every N depth frames (0 = none)")
      ->check(CLI::Range(0, 1000))
      ->capture_default_str();
  sub->add_option("--groundtruth-out", o->groundtruth_out,
                  "fakenect-record: write the ground truth (head.ply, landmarks.json, poses.csv) here, outside the recording");
  sub->add_option("--depth-format", o->depth_format,
                  "raw11 (the Kinect's 11-bit disparity, as libfreenect gives it) or mm (the same frames in millimetres, "
                  "round(z * 1000), 0 = no data, as OpenNI2 gives them; sidecar depth_format \"mm\"; --format facemorph only)")
      ->check(CLI::IsMember({"raw11", "mm"}))
      ->capture_default_str();
  sub->add_option("--board-columns", o->board.columns, "--scene board: holes per row")->check(CLI::Range(2, 20))->capture_default_str();
  sub->add_option("--board-rows", o->board.rows, "--scene board: rows of holes")->check(CLI::Range(2, 20))->capture_default_str();
  sub->add_option("--board-spacing-mm", o->board_spacing_mm, "--scene board: hole centre to centre")
      ->check(CLI::Range(20.0, 500.0))
      ->capture_default_str();
  sub->add_option("--board-hole-mm", o->board_hole_mm, "--scene board: hole diameter")->check(CLI::Range(5.0, 400.0))->capture_default_str();
  sub->callback([o, &chosen] { chosen = [o] { return run_simulate(*o); }; });
}

}  // namespace fm::tools
