// facemorph simulate --out DIR [--subject-seed N --sex f|m --fat F | --head H.ply --landmarks L.json]
//   [--frames 150] [--yaw-deg 40] [--distance-m 0.8] [--noise kinect1|none]
//   [--background wall|none] [--seed S] [--preview-png P.png]
// Writes a fakenect recording of the acquisition protocol with its ground truth.
#include <cinttypes>
#include <cstdio>
#include <map>
#include <memory>
#include <string>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "drivers/depth/fakenect_recording.h"
#include "sim/acquisition.h"
#include "sim/preview.h"
#include "storage/files/atomic_write.h"
#include "storage/files/landmarks_json.h"
#include "storage/files/ply.h"
#include "storage/files/png_image.h"
#include "tools/commands.h"
#include "tools/head_options.h"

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

std::string poses_csv(const sim::Trajectory& tr) {
  std::string out = "frame,timestamp,qw,qx,qy,qz,tx,ty,tz\n";
  char line[256];
  for (std::size_t i = 0; i < tr.time_s.size(); ++i) {
    const Eigen::Isometry3d T = tr.T_cam_head(i);
    const Eigen::Quaterniond q(T.rotation());
    const Vec3 t = T.translation();
    std::snprintf(line, sizeof line, "%zu,%.6f,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", i, tr.time_s[i], q.w(),
                  q.x(), q.y(), q.z(), t.x(), t.y(), t.z());
    out += line;
  }
  return out;
}

Status write_groundtruth(const std::filesystem::path& dir, const HeadModel& head, const sim::Trajectory& tr) {
  std::error_code ec;
  std::filesystem::create_directories(dir / "groundtruth", ec);
  if (ec) return make_error(ErrorCode::kIo, "cannot create " + (dir / "groundtruth").string() + ": " + ec.message());
  if (auto s = write_ply(dir / "groundtruth/head.ply", head.mesh); !s) return s;
  if (auto s = write_landmarks_json(dir / "groundtruth/landmarks.json", head.landmarks); !s) return s;
  return write_file_atomic(dir / "groundtruth/poses.csv", poses_csv(tr));
}

int run_simulate(SimulateOptions o) {
  auto head = load_head(o.head);
  if (!head) return fail(head.error().message, kExitBadInput);
  sim::KinectParams kinect;
  kinect.noise = o.noise == "none" ? sim::NoiseModel::kNone : sim::NoiseModel::kKinect1;
  o.acq.wall = o.background == "wall";
  sim::SessionRenderer renderer(head->mesh, head->landmarks, o.acq, kinect);
  nlohmann::ordered_json extra;
  extra["simulated"] = true;
  extra["simulation"] = {{"head", head->description}, {"noise", o.noise},        {"background", o.background},
                         {"seed", o.acq.seed},        {"frames", o.acq.frames}, {"yaw_deg", o.acq.yaw_deg},
                         {"distance_m", o.acq.distance_m}};
  extra["groundtruth"] = {{"head", "groundtruth/head.ply"},
                          {"landmarks", "groundtruth/landmarks.json"},
                          {"poses", "groundtruth/poses.csv"},
                          {"poses_convention", "head-to-camera: p_cam = R(q) p_head + t; camera x right, y down, z forward"}};
  RecordingSidecar sidecar;
  sidecar.intrinsics = kinect.intrinsics;
  sidecar.sidecar_json_extra = extra.dump();
  auto writer = FakenectWriter::create(o.out_dir, sidecar);
  if (!writer) return fail(writer.error().message, kExitBadInput);
  if (auto s = write_groundtruth(o.out_dir, *head, renderer.trajectory()); !s) return fail(s.error().message, kExitBadInput);
  std::vector<std::uint16_t> raw(static_cast<std::size_t>(kinect.intrinsics.width) *
                                 static_cast<std::size_t>(kinect.intrinsics.height));
  for (int i = 0; i < renderer.num_frames(); ++i) {
    renderer.render(i, raw);
    const double t = renderer.trajectory().time_s[static_cast<std::size_t>(i)];
    if (auto s = writer->write_depth(raw, t, static_cast<std::uint32_t>(i) * 2000000u); !s) {
      return fail(s.error().message, kExitBadInput);
    }
    if (i == 0 && !o.preview_png.empty()) {
      const auto img = sim::depth_preview(raw, 0.5, 1.6);
      if (auto s = write_png(o.preview_png, img, kinect.intrinsics.width, kinect.intrinsics.height, 1); !s) {
        return fail(s.error().message, kExitBadInput);
      }
    }
  }
  if (auto s = writer->finish(); !s) return fail(s.error().message, kExitBadInput);
  std::printf("facemorph simulate: %d frames of %s written to %s\n", renderer.num_frames(), head->description.c_str(),
              o.out_dir.c_str());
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
  sub->add_option("--preview-png", o->preview_png, "write the first depth frame as a PNG");
  sub->callback([o, &chosen] { chosen = [o] { return run_simulate(*o); }; });
}

}  // namespace fm::tools
