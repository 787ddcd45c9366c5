// facemorph calibrate DIR --out K.json [--columns 5 --rows 4 --spacing-mm 100 --hole-mm 50]
//   [--intrinsics FILE] [--json]
// The depth camera's focal lengths from a recording of the calibration board (algo/calib,
// docs/sensor_errors.md): a flat board with a grid of round holes at a measured spacing, held
// still nearer than anything else, a second or more of frames. Writes the intrinsics file that
// `--intrinsics` (CLI) and `intrinsics =` (facemorphd.conf) read: {"intrinsics": {fx, fy, cx,
// cy, width, height}, "calibration": {...how it was found}}.
#include <cstdio>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "algo/calib/board_calibration.h"
#include "drivers/depth/fakenect_recording.h"
#include "storage/files/atomic_write.h"
#include "tools/commands.h"
#include "tools/pipeline_steps.h"

namespace fm::tools {
namespace calibrate_command {  // this command's own names (fm_tools_lib is a unity build)
namespace {

// A flat board's depth departs from its plane by more than this (rms, after averaging the
// frames): the unit's depth distortion is larger than the literature's ~3 mm and is not corrected.
constexpr double kPlaneRmsNoticeM = 0.003;

struct CalibrateOptions {
  std::string dir, out;
  calib::BoardTarget target;
  double spacing_mm = 100.0, hole_mm = 50.0;
  bool json = false;
  RecordingOptions recording;
};

int fail(const std::string& what, int status) {
  std::fprintf(stderr, "facemorph calibrate: %s\n", what.c_str());
  return status;
}

int run_calibrate(const CalibrateOptions& o) {
  calib::BoardTarget target = o.target;
  target.spacing_m = o.spacing_mm * 1e-3;
  target.hole_diameter_m = o.hole_mm * 1e-3;
  if (target.hole_diameter_m >= 0.8 * target.spacing_m) return fail("--hole-mm must be below 0.8 x --spacing-mm", kExitBadInput);
  auto replay = replay_options(o.recording);
  if (!replay) return fail(replay.error().message, kExitBadInput);
  auto src = ReplaySource::open(o.dir, *replay);
  if (!src) return fail(src.error().message, kExitBadInput);
  const SensorInfo& info = (*src)->info();
  if (const std::string n = recording_notice((*src)->report(), info.intrinsics); !n.empty()) {
    std::fprintf(stderr, "facemorph calibrate: %s\n", n.c_str());
  }
  const Intrinsics& K = info.intrinsics;
  calib::DepthAverage average(K.width, K.height);
  std::vector<std::uint16_t> raw(static_cast<std::size_t>(K.width) * static_cast<std::size_t>(K.height));
  for (;;) {
    auto meta = (*src)->read(raw);
    if (!meta) return fail(meta.error().message, kExitBadInput);
    if (!meta->has_value()) break;
    average.add(raw, info.encoding);
  }
  if (average.frames() == 0) return fail(o.dir + ": no readable depth frame", kExitBadInput);
  auto cal = calib::calibrate_from_board(average.mean(), K, target);
  if (!cal) return fail(cal.error().message, kExitNotMeasurable);

  nlohmann::ordered_json c;
  c["method"] = "board with holes (algo/calib/board_calibration.h)";
  c["recording"] = o.dir;
  c["frames"] = average.frames();
  c["board"] = {{"columns", target.columns}, {"rows", target.rows}, {"spacing_mm", o.spacing_mm}, {"hole_diameter_mm", o.hole_mm}};
  c["declared"] = intrinsics_to_json(K);
  c["declared_source"] = info.intrinsics_source;
  c["scale_x"] = cal->scale_x;
  c["scale_y"] = cal->scale_y;
  c["scale_x_se"] = cal->scale_x_se;
  c["scale_y_se"] = cal->scale_y_se;
  c["holes_found"] = cal->holes_found;
  c["holes_expected"] = cal->holes_expected;
  c["pairs"] = cal->pairs;
  c["board_distance_m"] = cal->board_distance_m;
  c["board_tilt_deg"] = cal->board_tilt_deg;
  c["plane_rms_mm"] = cal->plane_rms_m * 1e3;
  c["spacing_rms_mm"] = {{"declared", cal->spacing_rms_declared_m * 1e3}, {"calibrated", cal->spacing_rms_calibrated_m * 1e3}};
  c["kept"] = "principal point, depth scale (a board facing the sensor fixes neither)";
  nlohmann::ordered_json file;
  file["intrinsics"] = intrinsics_to_json(cal->calibrated);
  file["calibration"] = c;
  if (auto s = write_file_atomic(o.out, file.dump(2) + "\n"); !s) return fail(s.error().message, kExitBadInput);

  if (cal->holes_found < cal->holes_expected) {
    std::fprintf(stderr, "facemorph calibrate: notice: %d of the board's %d holes found (the others out of view or not clear)\n",
                 cal->holes_found, cal->holes_expected);
  }
  if (cal->plane_rms_m > kPlaneRmsNoticeM) {
    std::fprintf(stderr,
                 "facemorph calibrate: notice: the board's depth departs from a plane by %.1f mm rms: this unit's depth "
                 "distortion is not corrected (docs/sensor_errors.md)\n",
                 cal->plane_rms_m * 1e3);
  }
  if (o.json) {
    std::printf("%s\n", file.dump(2).c_str());
  } else {
    std::printf("facemorph calibrate: fx %.2f (%+.2f %% +- %.2f %%), fy %.2f (%+.2f %% +- %.2f %%); %d of %d holes at %.2f m; written to %s\n",
                cal->calibrated.fx, (cal->scale_x - 1.0) * 100.0, cal->scale_x_se * 100.0, cal->calibrated.fy,
                (cal->scale_y - 1.0) * 100.0, cal->scale_y_se * 100.0, cal->holes_found, cal->holes_expected,
                cal->board_distance_m, o.out.c_str());
  }
  return kExitOk;
}

}  // namespace
}  // namespace calibrate_command

void add_calibrate_command(CLI::App& app, Runner& chosen) {
  using namespace calibrate_command;
  auto o = std::make_shared<CalibrateOptions>();
  CLI::App* sub = app.add_subcommand("calibrate", "the depth camera's focal lengths from a recording of a board with holes");
  sub->add_option("dir", o->dir, "recording of the board held still (fakenect format; `simulate --scene board` makes one)")->required();
  sub->add_option("--out", o->out, "intrinsics file to write (for --intrinsics and facemorphd.conf's intrinsics =)")->required();
  sub->add_option("--columns", o->target.columns, "holes per row")->check(CLI::Range(2, 20))->capture_default_str();
  sub->add_option("--rows", o->target.rows, "rows of holes")->check(CLI::Range(2, 20))->capture_default_str();
  sub->add_option("--spacing-mm", o->spacing_mm, "hole centre to centre, as measured on the board")
      ->check(CLI::Range(20.0, 500.0))
      ->capture_default_str();
  sub->add_option("--hole-mm", o->hole_mm, "hole diameter")->check(CLI::Range(5.0, 400.0))->capture_default_str();
  sub->add_flag("--json", o->json, "print the written file");
  add_recording_options(*sub, o->recording);
  sub->callback([o, &chosen] { chosen = [o] { return run_calibrate(*o); }; });
}

}  // namespace fm::tools
