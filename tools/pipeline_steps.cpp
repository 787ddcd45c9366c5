#include "tools/pipeline_steps.h"
#include "tools/percentile.h"

#include <sys/resource.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include <CLI/CLI.hpp>

#include "algo/pose/pose_angles.h"
#include "drivers/depth/fakenect_recording.h"
#include "sim/calibration_board.h"
#include "sim/preview.h"
#include "sim/random.h"
#include "storage/files/atomic_write.h"
#include "storage/files/landmarks_json.h"
#include "storage/files/ply.h"
#include "storage/files/png_image.h"
#include "tools/csv_table.h"

namespace fm::tools {
namespace {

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

// The ground truth (head.ply, landmarks.json, poses.csv) into `gt` (DIR/groundtruth for our format).
Status write_groundtruth(const std::filesystem::path& gt, const HeadModel& head, const sim::Trajectory& tr) {
  std::error_code ec;
  std::filesystem::create_directories(gt, ec);
  if (ec) return make_error(ErrorCode::kIo, "cannot create " + gt.string() + ": " + ec.message());
  if (auto s = write_ply(gt / "head.ply", head.mesh); !s) return s;
  if (auto s = write_landmarks_json(gt / "landmarks.json", head.landmarks); !s) return s;
  return write_file_atomic(gt / "poses.csv", poses_csv(tr));
}

// An RGB frame for fakenect-record's r- files: the depth preview in grey (the simulator has no
// colour camera; nothing reads these but a viewer).
void rgb_of_depth(std::span<const std::uint16_t> raw, std::vector<std::uint8_t>& rgb) {
  const auto grey = sim::depth_preview(raw, 0.5, 2.5);
  rgb.resize(3 * grey.size());
  for (std::size_t i = 0; i < grey.size(); ++i) rgb[3 * i] = rgb[3 * i + 1] = rgb[3 * i + 2] = grey[i];
}

// groundtruth/labels/NNNN.pgm: 8-bit binary PGM (maxval 255), one sim::PixelLabel value per pixel.
Status write_label_image(const std::filesystem::path& gt, int frame, std::span<const sim::PixelLabel> labels,
                         const Intrinsics& intr, std::string& buffer) {
  char name[32];
  std::snprintf(name, sizeof name, "%04d.pgm", frame);
  buffer = "P5\n" + std::to_string(intr.width) + " " + std::to_string(intr.height) + "\n255\n";
  for (const sim::PixelLabel l : labels) buffer.push_back(static_cast<char>(l));
  return write_file_atomic(gt / "labels" / name, buffer);
}

std::string frames_csv(const sim::AcquisitionParams& acq) {
  std::string out = "frame,head_visible,hand_visible\n";
  for (int i = 0; i < acq.frames; ++i) {
    out += std::to_string(i) + "," + (acq.clutter.person_in(i) ? "1" : "0") + "," + (acq.clutter.hand_in(i) ? "1" : "0") + "\n";
  }
  return out;
}

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

double peak_rss_mb() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return static_cast<double>(ru.ru_maxrss) / 1024.0;  // Linux reports KiB
}

// What both simulated scenes (a head, the calibration board) share about their files: our
// format or exactly fakenect-record's, where the ground truth goes (DIR/groundtruth in ours;
// only --groundtruth-out with fakenect-record's, outside the recording) and the first time stamp.
struct RecordingLayout {
  bool record_format = false;
  std::filesystem::path groundtruth;  // empty: none is written
  double t0 = 0.0;                    // fakenect-record's stamps are the wall clock: a fixed start keeps the bytes reproducible
};

Result<RecordingLayout> recording_layout(const SimulationSpec& spec, const std::filesystem::path& dir) {
  RecordingLayout l;
  l.record_format = spec.format == "fakenect-record";
  if (!l.record_format && spec.format != "facemorph") return make_error(ErrorCode::kInvalidArgument, "--format: facemorph or fakenect-record");
  if (!l.record_format && !spec.groundtruth_dir.empty()) {
    return make_error(ErrorCode::kInvalidArgument, "--groundtruth-out is for --format fakenect-record (ours keeps it in DIR/groundtruth)");
  }
  l.groundtruth = !spec.groundtruth_dir.empty() ? std::filesystem::path(spec.groundtruth_dir)
                  : l.record_format             ? std::filesystem::path()
                                                : dir / "groundtruth";
  l.t0 = l.record_format ? 1765900000.0 : 0.0;
  return l;
}

// The files that go with simulated depth frame i (written at t, ts), as fakenect-record
// interleaves them: an accelerometer dump after each depth frame (ours too with --accel), an
// RGB frame every rgb_every; and the first frame's preview PNG if asked for.
Status write_frame_companions(FakenectWriter& writer, const SimulationSpec& spec, const RecordingLayout& layout,
                              std::span<const std::uint16_t> raw, const Intrinsics& K, int i, double t, std::uint32_t ts,
                              const std::array<std::int16_t, 3>& accel, std::vector<std::uint8_t>& rgb) {
  if (layout.record_format || spec.accel) {
    if (auto s = writer.write_accel(accel, t + 0.001, ts); !s) return s;
  }
  if (layout.record_format && spec.rgb_every > 0 && i % spec.rgb_every == 0) {
    rgb_of_depth(raw, rgb);
    if (auto s = writer.write_rgb(rgb, t + 0.012, ts + 700000u); !s) return s;
  }
  if (i == 0 && !spec.preview_png.empty()) {
    const auto img = sim::depth_preview(raw, 0.5, 2.5);
    if (auto s = write_png(spec.preview_png, img, K.width, K.height, 1); !s) return s;
  }
  return {};
}

}  // namespace

nlohmann::ordered_json sensor_errors_to_json(const sim::SensorErrors& e) {
  return {{"focal_error", e.focal_error},         {"distortion_mm_at_1m", e.distortion_mm_at_1m},
          {"banding_raw", e.banding_raw},         {"banding_period_px", e.banding_period_px},
          {"noise_correlation", e.noise_correlation}, {"unit_seed", e.unit_seed}};
}

bool has_clutter(const SimulationSpec& spec) {
  const sim::ClutterParams& c = spec.acq.clutter;
  return spec.scene != "clean" || c.hair || c.chair || c.second_person || c.hand_first >= 0 || c.empty_frames > 0;
}

Result<int> write_simulated_recording(const HeadModel& head, const SimulationSpec& spec, const std::filesystem::path& dir) {
  sim::KinectParams kinect;
  kinect.noise = spec.noise == "none" ? sim::NoiseModel::kNone : sim::NoiseModel::kKinect1;
  kinect.errors = spec.errors;
  sim::AcquisitionParams acq = spec.acq;
  acq.wall = spec.background == "wall";
  if (spec.scene == "room") {
    acq.clutter.hair = acq.clutter.chair = acq.clutter.second_person = true;
    acq.wall_behind_m = 2.0;
    if (acq.clutter.hand_first < 0) {
      acq.clutter.hand_first = 60;
      acq.clutter.hand_last = 70;
    }
  }
  if (acq.clutter.empty_frames >= acq.frames) {
    return make_error(ErrorCode::kInvalidArgument, "--empty-frames must be below --frames");
  }
  const bool labels = spec.labels || has_clutter(spec);
  sim::SessionRenderer renderer(head.mesh, head.landmarks, acq, kinect, head.extras);
  nlohmann::ordered_json extra;
  extra["simulated"] = true;
  extra["simulation"] = {{"head", head.description}, {"noise", spec.noise},   {"background", spec.background},
                         {"seed", acq.seed},         {"frames", acq.frames}, {"yaw_deg", acq.yaw_deg}, {"start_phase", acq.start_phase},
                         {"distance_m", acq.distance_m}};
  extra["groundtruth"] = {{"head", "groundtruth/head.ply"},
                          {"landmarks", "groundtruth/landmarks.json"},
                          {"poses", "groundtruth/poses.csv"},
                          {"poses_convention", "head-to-camera: p_cam = R(q) p_head + t; camera x right, y down, z forward"}};
  if (has_clutter(spec) || acq.turn_speed != 1.0) {  // only then: clean recordings stay as they were
    extra["simulation"]["scene"] = spec.scene;
    extra["simulation"]["turn_speed"] = acq.turn_speed;
    extra["simulation"]["empty_frames"] = acq.clutter.empty_frames;
    if (acq.clutter.hand_first >= 0) extra["simulation"]["hand_frames"] = {acq.clutter.hand_first, acq.clutter.hand_last};
  }
  if (spec.errors.any()) {  // only then: recordings of the ideal sensor stay as they were
    extra["simulation"]["sensor_errors"] = sensor_errors_to_json(spec.errors);
  }
  if (labels) {
    extra["groundtruth"]["labels"] = "groundtruth/labels/NNNN.pgm";
    extra["groundtruth"]["labels_convention"] =
        "P5 8-bit, one value per pixel: 0 background/wall, 1 face, 2 neck, 3 hair, 4 torso, 5 other object";
    extra["groundtruth"]["frames"] = "groundtruth/frames.csv";
  }
  auto layout = recording_layout(spec, dir);
  if (!layout) return std::move(layout).error();
  const bool record_format = layout->record_format;
  if (record_format && labels && spec.groundtruth_dir.empty()) {
    return make_error(ErrorCode::kInvalidArgument, "labels and clutter need --groundtruth-out with --format fakenect-record");
  }
  const std::filesystem::path& gt = layout->groundtruth;
  if (spec.depth_format != "raw11" && spec.depth_format != "mm") {
    return make_error(ErrorCode::kInvalidArgument, "--depth-format: raw11 or mm, not '" + spec.depth_format + "'");
  }
  const bool millimetres = spec.depth_format == "mm";
  if (millimetres && record_format) {
    return make_error(ErrorCode::kInvalidArgument, "--depth-format mm needs --format facemorph (fakenect-record's frames are disparities)");
  }
  RecordingSidecar sidecar;
  sidecar.intrinsics = kinect.intrinsics;
  sidecar.encoding = millimetres ? DepthEncoding::kMillimetres : DepthEncoding::kKinectDisparity11;
  sidecar.sidecar_json_extra = extra.dump();
  sidecar.write = !record_format;
  auto writer = FakenectWriter::create(dir, sidecar);
  if (!writer) return std::move(writer).error();
  if (!gt.empty()) {
    if (auto s = write_groundtruth(gt, head, renderer.trajectory()); !s) return std::move(s).error();
  }
  // Gravity as the fixed sensor's accelerometer sees it (the head's frame has +y up).
  const std::array<std::int16_t, 3> accel =
      kinect_accel_counts(renderer.trajectory().T_cam_world.linear() * Vec3(0.0, -1.0, 0.0));
  std::vector<std::uint8_t> rgb;
  std::string label_bytes;
  if (labels) {
    std::error_code ec;
    std::filesystem::create_directories(gt / "labels", ec);
    if (ec) return make_error(ErrorCode::kIo, "cannot create " + (gt / "labels").string() + ": " + ec.message());
    if (auto s = write_file_atomic(gt / "frames.csv", frames_csv(acq)); !s) return std::move(s).error();
  }
  std::vector<std::uint16_t> raw(static_cast<std::size_t>(kinect.intrinsics.width) *
                                 static_cast<std::size_t>(kinect.intrinsics.height));
  std::vector<std::uint16_t> mm(millimetres ? raw.size() : 0);
  for (int i = 0; i < renderer.num_frames(); ++i) {
    renderer.render(i, raw);
    const double t = layout->t0 + renderer.trajectory().time_s[static_cast<std::size_t>(i)];
    const auto ts = static_cast<std::uint32_t>(i) * 2000000u;
    if (millimetres) {
      // The depth each disparity stands for, rounded to the millimetre (no data stays 0).
      for (std::size_t k = 0; k < raw.size(); ++k) mm[k] = static_cast<std::uint16_t>(std::lround(kinect_raw_to_metres(raw[k]) * 1000.0));
    }
    if (auto s = writer->write_depth(millimetres ? mm : raw, t, ts); !s) return std::move(s).error();
    if (auto s = write_frame_companions(*writer, spec, *layout, raw, kinect.intrinsics, i, t, ts, accel, rgb); !s) {
      return std::move(s).error();
    }
    if (labels) {
      if (auto s = write_label_image(gt, i, renderer.labels(), kinect.intrinsics, label_bytes); !s) return std::move(s).error();
    }
  }
  if (auto s = writer->finish(); !s) return std::move(s).error();
  return renderer.num_frames();
}

Result<int> write_board_recording(const SimulationSpec& spec, const calib::BoardTarget& target, const sim::BoardPose& pose,
                                  const std::filesystem::path& dir) {
  auto layout = recording_layout(spec, dir);
  if (!layout) return std::move(layout).error();
  if (spec.depth_format != "raw11") return make_error(ErrorCode::kInvalidArgument, "--scene board: the Kinect's disparity frames only (--depth-format raw11)");
  if (spec.scene != "board" || spec.labels || spec.acq.clutter.hand_first >= 0 || spec.acq.clutter.empty_frames > 0) {
    return make_error(ErrorCode::kInvalidArgument, "--scene board: no labels, hand or empty frames");
  }
  sim::KinectParams kinect;
  kinect.noise = spec.noise == "none" ? sim::NoiseModel::kNone : sim::NoiseModel::kKinect1;
  kinect.errors = spec.errors;
  sim::KinectSimulator sensor(kinect);
  const sim::BoardScene scene(target, pose);
  nlohmann::ordered_json board = {{"columns", target.columns},
                                  {"rows", target.rows},
                                  {"spacing_mm", target.spacing_m * 1e3},
                                  {"hole_diameter_mm", target.hole_diameter_m * 1e3},
                                  {"distance_m", pose.distance_m},
                                  {"yaw_deg", pose.yaw_deg},
                                  {"pitch_deg", pose.pitch_deg},
                                  {"roll_deg", pose.roll_deg},
                                  {"wall_behind_m", pose.wall_behind_m}};
  nlohmann::ordered_json extra;
  extra["simulated"] = true;
  extra["simulation"] = {{"scene", "board"}, {"board", board}, {"noise", spec.noise}, {"seed", spec.acq.seed}, {"frames", spec.acq.frames}};
  if (spec.errors.any()) extra["simulation"]["sensor_errors"] = sensor_errors_to_json(spec.errors);
  extra["groundtruth"] = {{"board", "groundtruth/board.json"}};
  RecordingSidecar sidecar;
  sidecar.intrinsics = kinect.intrinsics;
  sidecar.sidecar_json_extra = extra.dump();
  sidecar.write = !layout->record_format;
  auto writer = FakenectWriter::create(dir, sidecar);
  if (!writer) return std::move(writer).error();
  const std::filesystem::path& gt = layout->groundtruth;
  if (!gt.empty()) {
    // The truth a calibration is checked against: the unit's real focal lengths and the holes.
    Intrinsics truth = kinect.intrinsics;
    truth.fx *= 1.0 + spec.errors.focal_error;
    truth.fy *= 1.0 + spec.errors.focal_error;
    nlohmann::ordered_json j;
    j["board"] = board;
    j["true_intrinsics"] = intrinsics_to_json(truth);
    j["declared_intrinsics"] = intrinsics_to_json(kinect.intrinsics);
    nlohmann::ordered_json holes = nlohmann::ordered_json::array();
    for (const Vec3& c : scene.hole_centres_cam()) holes.push_back({c.x(), c.y(), c.z()});
    j["hole_centres_cam_m"] = holes;
    std::error_code ec;
    std::filesystem::create_directories(gt, ec);
    if (ec) return make_error(ErrorCode::kIo, "cannot create " + gt.string() + ": " + ec.message());
    if (auto s = write_file_atomic(gt / "board.json", j.dump(2) + "\n"); !s) return std::move(s).error();
  }
  const std::array<std::int16_t, 3> accel = kinect_accel_counts(Vec3(0.0, 1.0, 0.0));  // a level sensor
  std::vector<std::uint16_t> raw(static_cast<std::size_t>(kinect.intrinsics.width) * static_cast<std::size_t>(kinect.intrinsics.height));
  std::vector<std::uint8_t> rgb;
  for (int i = 0; i < spec.acq.frames; ++i) {
    scene.render(sensor, sim::mix_seed(spec.acq.seed, static_cast<std::uint64_t>(i)), raw);
    const double t = layout->t0 + i / 30.0;
    const auto ts = static_cast<std::uint32_t>(i) * 2000000u;
    if (auto s = writer->write_depth(raw, t, ts); !s) return std::move(s).error();
    if (auto s = write_frame_companions(*writer, spec, *layout, raw, kinect.intrinsics, i, t, ts, accel, rgb); !s) {
      return std::move(s).error();
    }
  }
  if (auto s = writer->finish(); !s) return std::move(s).error();
  return spec.acq.frames;
}

// Ground-truth head poses of a simulated recording (groundtruth/poses.csv, head-to-camera), or
// an empty vector when the recording has none. A present but malformed file is an error.
Result<std::vector<Eigen::Isometry3d>> read_true_poses(const std::filesystem::path& dir, std::size_t frames) {
  const std::filesystem::path path = dir / "groundtruth" / "poses.csv";
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return std::vector<Eigen::Isometry3d>{};
  auto table = read_csv_table(path.string());
  if (!table) return std::move(table).error();
  std::array<Eigen::VectorXd, 7> c;
  const std::array<const char*, 7> names{"qw", "qx", "qy", "qz", "tx", "ty", "tz"};
  for (std::size_t k = 0; k < names.size(); ++k) {
    auto col = table->numeric_column(names[k]);
    if (!col) return std::move(col).error();
    c[k] = std::move(*col);
  }
  if (static_cast<std::size_t>(c[0].size()) != frames) {
    return make_error(ErrorCode::kParse, path.string() + ": " + std::to_string(c[0].size()) + " poses for " +
                                             std::to_string(frames) + " frames");
  }
  std::vector<Eigen::Isometry3d> poses(frames);
  for (Eigen::Index i = 0; i < static_cast<Eigen::Index>(frames); ++i) {
    const Eigen::Quaterniond q(c[0][i], c[1][i], c[2][i], c[3][i]);
    if (!std::isfinite(q.norm()) || std::fabs(q.norm() - 1.0) > 1e-6 || !std::isfinite(c[4][i] + c[5][i] + c[6][i])) {
      return make_error(ErrorCode::kParse, path.string() + ": pose " + std::to_string(i) + " is not a unit quaternion and a finite translation");
    }
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = q.toRotationMatrix();
    T.translation() = Vec3(c[4][i], c[5][i], c[6][i]);
    poses[static_cast<std::size_t>(i)] = T;
  }
  return poses;
}

namespace {

// Trajectory errors against the truth, relative to the frame that set the world (as the
// reconstruction's world is that frame's camera carried by the head): per tracked frame, the
// rotation angle of truth^-1 * estimate and the displacement of the head centre (the volume
// centre: a camera-origin translation would mix in ~14 mm per degree of rotation error).
nlohmann::ordered_json trajectory_errors(const std::vector<Eigen::Isometry3d>& T_cam_head, int world_frame,
                                         const std::vector<std::pair<int, Eigen::Isometry3d>>& estimates,
                                         const Vec3& pivot_world) {
  std::vector<double> rot_deg, trans_mm;
  for (const auto& [k, est] : estimates) {
    const Eigen::Isometry3d truth = T_cam_head[static_cast<std::size_t>(world_frame)] *
                                    T_cam_head[static_cast<std::size_t>(k)].inverse();
    const Eigen::Isometry3d err = truth.inverse() * est;
    const double c = std::clamp((err.linear().trace() - 1.0) / 2.0, -1.0, 1.0);
    rot_deg.push_back(std::acos(c) * 180.0 / 3.14159265358979323846);
    trans_mm.push_back((est * (truth.inverse() * pivot_world) - pivot_world).norm() * 1e3);
  }
  nlohmann::ordered_json j;
  j["frames_compared"] = estimates.size();
  j["rotation_deg"] = {{"median", percentile(rot_deg, 0.5)}, {"p95", percentile(rot_deg, 0.95)},
                       {"max", percentile(rot_deg, 1.0)}};
  j["head_centre_mm"] = {{"median", percentile(trans_mm, 0.5)}, {"p95", percentile(trans_mm, 0.95)},
                         {"max", percentile(trans_mm, 1.0)}};
  return j;
}

// The head pose during a scan (reconstruct --head-finder pose): the pose estimator's measurement at the
// frame that set the world (the protocol starts facing the sensor, where the generic face fits
// best) carried to frame k by the reconstruction's own tracking: T_cam_head(k) =
// T_world_cam(k)^-1 T_cam_head(world frame) (world = that frame's camera). Errors per angle
// (pose_angles convention) and of the head centre, against the truth, per tracked frame.
nlohmann::ordered_json scan_pose_errors(const std::vector<Eigen::Isometry3d>& truth, const Eigen::Isometry3d& T_cam_head0,
                                        const std::vector<std::pair<int, Eigen::Isometry3d>>& estimates) {
  constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;
  std::vector<double> yaw, pitch, roll, centre;
  for (const auto& [k, T_world_cam] : estimates) {
    const Eigen::Isometry3d est = T_world_cam.inverse() * T_cam_head0;
    const Eigen::Isometry3d& t = truth[static_cast<std::size_t>(k)];
    const pose::PoseAngles a = pose::pose_angles(est.linear().cast<float>());
    const pose::PoseAngles b = pose::pose_angles(t.linear().cast<float>());
    yaw.push_back(std::fabs(pose::angle_difference(a.yaw, b.yaw)) * kRadToDeg);
    pitch.push_back(std::fabs(pose::angle_difference(a.pitch, b.pitch)) * kRadToDeg);
    roll.push_back(std::fabs(pose::angle_difference(a.roll, b.roll)) * kRadToDeg);
    centre.push_back((est.translation() - t.translation()).norm() * 1e3);
  }
  nlohmann::ordered_json j;
  j["frames_compared"] = estimates.size();
  const auto add = [&](const char* name, std::vector<double>& v) {
    j[name] = {{"median", percentile(v, 0.5)}, {"p95", percentile(v, 0.95)}, {"max", percentile(v, 1.0)}};
  };
  add("yaw_deg", yaw);
  add("pitch_deg", pitch);
  add("roll_deg", roll);
  add("centre_mm", centre);
  return j;
}

}  // namespace

void add_recording_options(CLI::App& sub, RecordingOptions& o) {
  sub.add_option("--intrinsics", o.intrinsics,
                 "a calibrated sensor's intrinsics (JSON: fx, fy, cx, cy, width, height); default: the recording's "
                 "facemorph.json, else the Kinect v1 defaults");
}

Result<ReplayOptions> replay_options(const RecordingOptions& o) {
  ReplayOptions r;
  if (o.intrinsics.empty()) return r;
  auto K = read_intrinsics_file(o.intrinsics);
  if (!K) return std::move(K).error();
  r.intrinsics = *K;
  return r;
}

std::string recording_notice(const ReplayReport& r, const Intrinsics& K) {
  if (r.has_sidecar || r.intrinsics_source == "given") return {};
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "notice: no facemorph.json in the recording: Kinect v1 default intrinsics (fx = fy = %.3f, cx = %.1f, cy = %.1f); "
                "give --intrinsics FILE for a calibrated sensor",
                K.fx, K.cx, K.cy);
  return buf;
}

nlohmann::ordered_json recording_report_json(const ReplayReport& r, const SensorInfo& info) {
  nlohmann::ordered_json j;
  j["sidecar"] = r.has_sidecar;
  j["intrinsics_source"] = r.intrinsics_source;
  j["listed"] = {{"depth", r.depth_listed}, {"rgb", r.rgb_listed}, {"accel", r.accel_listed}, {"other", r.other_listed}};
  j["skipped"] = {{"missing", r.skipped_missing},       {"truncated", r.skipped_truncated},
                  {"duplicate", r.skipped_duplicate},   {"out_of_order", r.skipped_out_of_order},
                  {"unreadable", r.skipped_unreadable}};
  j["gaps"] = r.gaps;
  j["frames_lost_in_gaps"] = r.frames_lost_in_gaps;
  j["accel_samples"] = r.accel_samples;
  if (info.gravity_cam) {
    const Vec3& g = *info.gravity_cam;
    constexpr double kDeg = 180.0 / 3.14159265358979323846;
    // Sensor tilt from gravity (camera x right, y down, z forward): pitch > 0 looks up.
    j["sensor_pitch_deg"] = std::atan2(-g.z(), g.y()) * kDeg;
    j["sensor_roll_deg"] = std::atan2(g.x(), g.y()) * kDeg;
  }
  return j;
}

Result<ReconstructionRun> reconstruct_recording(const std::filesystem::path& dir, const pose::FaceModel* pose_model,
                                                std::string* frames_csv, const ssm::ShapeModel* shape_model,
                                                const ReplayOptions& replay) {
  const auto t_start = Clock::now();
  auto src = ReplaySource::open(dir, replay);
  if (!src) return std::move(src).error();
  // Ground truth is per listed depth frame (a skipped frame keeps its row).
  auto true_poses = read_true_poses(dir, static_cast<std::size_t>((*src)->report().depth_listed));
  if (!true_poses) return std::move(true_poses).error();
  const bool tracker_used = pose_model != nullptr;
  scan::ScanConfig cfg;
  cfg.intrinsics = (*src)->info().intrinsics;
  cfg.encoding = (*src)->info().encoding;
  cfg.head_finder = tracker_used ? scan::HeadFinder::kPose : scan::HeadFinder::kRoi;
  cfg.max_frames = std::max<int>(1, static_cast<int>((*src)->num_frames()));
  ReconstructionRun run;
  // Said once, on stderr, whatever happens next (a recording as fakenect-record writes it).
  if (const std::string n = recording_notice((*src)->report(), cfg.intrinsics); !n.empty()) std::fprintf(stderr, "facemorph: %s\n", n.c_str());
  run.session = std::make_unique<scan::ScanSession>(cfg, scan::ScanModels{shape_model, pose_model});
  scan::ScanSession& session = *run.session;
  session.start((*src)->info().gravity_cam);
  if (frames_csv != nullptr) {
    *frames_csv = "frame,time_s,head_found,trusted,fused,quality,reseeded,mask_pixels,pose,yaw_deg,pitch_deg,roll_deg,x_m,y_m,z_m\n";
  }
  std::vector<std::uint16_t> raw(static_cast<std::size_t>(cfg.intrinsics.width) * static_cast<std::size_t>(cfg.intrinsics.height));
  std::vector<int> source_of;  // session frame -> listed frame (for the ground truth)
  for (;;) {
    auto meta = (*src)->read(raw);
    if (!meta) return std::move(meta).error();
    if (!meta->has_value()) break;
    const scan::FrameRecord& r = session.push(raw, (*meta)->time_s);
    if (r.index >= 0) source_of.push_back(static_cast<int>((*meta)->source_index));
    if (frames_csv != nullptr) {
      // The head pose of the frame (the pose finder's: measured, else the filter's), in the
      // convention of docs/pose.md (pose_angles: yaw, pitch, roll of head-to-camera; centre in
      // camera metres); empty without a pose.
      char pose[160] = ",,,,,,";
      if (r.pose_valid) {
        constexpr double kDeg = 180.0 / 3.14159265358979323846;
        const pose::PoseAngles a = pose::pose_angles(r.T_cam_head.linear());
        const Eigen::Vector3f t = r.T_cam_head.translation();
        std::snprintf(pose, sizeof pose, "%s,%.2f,%.2f,%.2f,%.4f,%.4f,%.4f", r.pose_measured ? "measured" : "filtered", a.yaw * kDeg,
                      a.pitch * kDeg, a.roll * kDeg, t.x(), t.y(), t.z());
      }
      char line[320];
      std::snprintf(line, sizeof line, "%d,%.6f,%d,%d,%d,%s,%d,%d,%s\n", r.index, r.time_s, r.head_found ? 1 : 0, r.trusted ? 1 : 0,
                    r.fused ? 1 : 0, r.head_found ? recon::track_quality_name(r.quality) : "none", r.reseeded ? 1 : 0, r.mask_pixels,
                    pose);
      *frames_csv += line;
    }
  }
  const double frames_rss_mb = peak_rss_mb();
  auto surface = session.build_surface();
  if (!surface) return std::move(surface).error();
  const scan::FrameSummary f = session.frame_summary();
  const scan::StageSamples& t = session.stage_samples();
  std::vector<std::pair<int, Eigen::Isometry3d>> estimates;  // tracked frames (not lost)
  for (const scan::FrameRecord& r : session.frame_records()) {
    if (r.tracked) estimates.emplace_back(source_of[static_cast<std::size_t>(r.index)], r.T_world_cam.cast<double>());
  }
  nlohmann::ordered_json& j = run.profile;
  j["frames_total"] = f.total;
  j["frames_fused"] = f.fused;
  j["frames_lost"] = f.lost;
  j["lost_runs"] = f.lost_runs;
  j["longest_lost_run"] = f.longest_lost_run;
  j["longest_unfused_run"] = f.longest_unfused_run;
  j["frames_without_head"] = f.without_head;
  const std::array<std::pair<const char*, recon::Stage>, 4> stages{
      {{"preprocess", recon::Stage::kPreprocess}, {"track", recon::Stage::kTrack},
       {"integrate", recon::Stage::kIntegrate}, {"raycast", recon::Stage::kRaycast}}};
  const auto stat = [](const std::vector<double>& v) {
    return nlohmann::ordered_json{{"median_ms", percentile(v, 0.5)}, {"p95_ms", percentile(v, 0.95)}};
  };
  for (const auto& [name, stage] : stages) j[name] = stat(t.stage_ms[static_cast<std::size_t>(stage)]);
  if (tracker_used) {
    // raw frame -> head pose, Kalman filter, face + neck mask (algo/pose), before the core
    j["head"] = stat(t.stage_ms[static_cast<std::size_t>(recon::Stage::kHead)]);
  }
  // frame: the core's four stages (preprocess + track + integrate + raycast) per frame;
  // frame_with_head adds the head stage (--head-finder pose).
  j["frame"] = stat(t.core_ms);
  if (tracker_used) j["frame_with_head"] = stat(t.frame_ms);
  const TriMesh& mesh = session.mesh();
  j["points"] = surface->points;
  j["poisson_ms"] = surface->poisson_ms;
  j["trim_ms"] = surface->trim_ms;
  j["smooth_ms"] = surface->smooth_ms;
  j["mesh"] = {{"vertices", mesh.num_vertices()}, {"faces", mesh.num_faces()}, {"clean_face_mesh", surface->mesh.is_clean_face_mesh()}};
  if (!true_poses->empty()) {
    const int world = source_of[static_cast<std::size_t>(session.world_frame())];
    j["trajectory"] = trajectory_errors(*true_poses, world, estimates, session.volume_centre_world());
    if (tracker_used) j["scan_pose"] = scan_pose_errors(*true_poses, session.T_cam_head_at_world_frame(), estimates);
  }
  j["recording"] = recording_report_json((*src)->report(), (*src)->info());
  j["total_s"] = ms_since(t_start) / 1e3;
  j["frames_peak_rss_mb"] = frames_rss_mb;
  j["peak_rss_mb"] = peak_rss_mb();
  char line[256];
  std::snprintf(line, sizeof line, "%d frames, %d fused, %d lost, %d without a head; %zu points -> %zu vertices (%s)",
                f.total, f.fused, f.lost, f.without_head, surface->points, mesh.num_vertices(),
                surface->mesh.is_clean_face_mesh() ? "clean" : "NOT clean");
  run.summary = line;
  return run;
}

void add_verdict_timings(nlohmann::ordered_json& profile, const scan::ScanVerdict& v) {
  profile["landmarks_ms"] = v.fit_ms;
  profile["measure_ms"] = v.measure_ms;
  profile["after_last_frame_ms"] = profile["poisson_ms"].get<double>() + profile["trim_ms"].get<double>() +
                                   profile["smooth_ms"].get<double>() + v.fit_ms + v.measure_ms;
}

int reconstruction_exit_status(const Error& e) { return e.code == ErrorCode::kNumerical ? 3 : 2; }

}  // namespace fm::tools
