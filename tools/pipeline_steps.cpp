#include "tools/pipeline_steps.h"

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

#include "algo/mesh/mesh_checks.h"
#include "algo/pose/head_tracker.h"
#include "algo/recon/reconstructor.h"
#include "algo/surface/poisson_reconstructor.h"
#include "algo/surface/smooth_mesh.h"
#include "algo/surface/trim_to_observed.h"
#include "drivers/depth/fakenect_recording.h"
#include "sim/preview.h"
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

Status write_groundtruth(const std::filesystem::path& dir, const HeadModel& head, const sim::Trajectory& tr) {
  std::error_code ec;
  std::filesystem::create_directories(dir / "groundtruth", ec);
  if (ec) return make_error(ErrorCode::kIo, "cannot create " + (dir / "groundtruth").string() + ": " + ec.message());
  if (auto s = write_ply(dir / "groundtruth/head.ply", head.mesh); !s) return s;
  if (auto s = write_landmarks_json(dir / "groundtruth/landmarks.json", head.landmarks); !s) return s;
  return write_file_atomic(dir / "groundtruth/poses.csv", poses_csv(tr));
}

// groundtruth/labels/NNNN.pgm: 8-bit binary PGM (maxval 255), one sim::PixelLabel value per pixel.
Status write_label_image(const std::filesystem::path& dir, int frame, std::span<const sim::PixelLabel> labels,
                         const Intrinsics& intr, std::string& buffer) {
  char name[32];
  std::snprintf(name, sizeof name, "%04d.pgm", frame);
  buffer = "P5\n" + std::to_string(intr.width) + " " + std::to_string(intr.height) + "\n255\n";
  for (const sim::PixelLabel l : labels) buffer.push_back(static_cast<char>(l));
  return write_file_atomic(dir / "groundtruth" / "labels" / name, buffer);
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

// Times the stages of each frame: the clock lives here, not in algo.
class StageTimer final : public recon::StageObserver {
 public:
  explicit StageTimer(std::size_t frames) {
    for (auto& v : ms_) v.reserve(frames);
    totals_.reserve(frames);
    core_totals_.reserve(frames);
  }
  // Starts a frame (and closes the previous one).
  void start() noexcept {
    finish();
    frame_start_ = last_ = Clock::now();
    head_ms_ = 0.0;
    in_frame_ = true;
  }
  // Closes the current frame: its total is the time from start() to its last stage; the core's
  // total leaves out the head stage (the reconstruction core's four stages only).
  void finish() noexcept {
    if (in_frame_ && totals_.size() < totals_.capacity()) {
      const double total = std::chrono::duration<double, std::milli>(last_ - frame_start_).count();
      totals_.push_back(total);
      core_totals_.push_back(total - head_ms_);
    }
    in_frame_ = false;
  }
  void stage_done(recon::Stage stage) noexcept override {
    const auto now = Clock::now();
    const double ms = std::chrono::duration<double, std::milli>(now - last_).count();
    auto& v = ms_[static_cast<std::size_t>(stage)];
    if (v.size() < v.capacity()) v.push_back(ms);
    if (stage == recon::Stage::kHead) head_ms_ += ms;
    last_ = now;
  }
  const std::vector<double>& samples(recon::Stage s) const { return ms_[static_cast<std::size_t>(s)]; }
  const std::vector<double>& frame_totals() const { return totals_; }
  const std::vector<double>& core_totals() const { return core_totals_; }

 private:
  std::array<std::vector<double>, recon::kNumStages> ms_;
  std::vector<double> totals_, core_totals_;
  Clock::time_point last_, frame_start_;
  double head_ms_ = 0.0;
  bool in_frame_ = false;
};

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const auto i = static_cast<std::size_t>(pos);
  const double f = pos - static_cast<double>(i);
  return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
}

double peak_rss_mb() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return static_cast<double>(ru.ru_maxrss) / 1024.0;  // Linux reports KiB
}

}  // namespace

bool has_clutter(const SimulationSpec& spec) {
  const sim::ClutterParams& c = spec.acq.clutter;
  return spec.scene != "clean" || c.hair || c.chair || c.second_person || c.hand_first >= 0 || c.empty_frames > 0;
}

Result<int> write_simulated_recording(const HeadModel& head, const SimulationSpec& spec, const std::filesystem::path& dir) {
  sim::KinectParams kinect;
  kinect.noise = spec.noise == "none" ? sim::NoiseModel::kNone : sim::NoiseModel::kKinect1;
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
  if (labels) {
    extra["groundtruth"]["labels"] = "groundtruth/labels/NNNN.pgm";
    extra["groundtruth"]["labels_convention"] =
        "P5 8-bit, one value per pixel: 0 background/wall, 1 face, 2 neck, 3 hair, 4 torso, 5 other object";
    extra["groundtruth"]["frames"] = "groundtruth/frames.csv";
  }
  RecordingSidecar sidecar;
  sidecar.intrinsics = kinect.intrinsics;
  sidecar.sidecar_json_extra = extra.dump();
  auto writer = FakenectWriter::create(dir, sidecar);
  if (!writer) return std::move(writer).error();
  if (auto s = write_groundtruth(dir, head, renderer.trajectory()); !s) return std::move(s).error();
  std::string label_bytes;
  if (labels) {
    std::error_code ec;
    std::filesystem::create_directories(dir / "groundtruth" / "labels", ec);
    if (ec) return make_error(ErrorCode::kIo, "cannot create " + (dir / "groundtruth" / "labels").string() + ": " + ec.message());
    if (auto s = write_file_atomic(dir / "groundtruth" / "frames.csv", frames_csv(acq)); !s) return std::move(s).error();
  }
  std::vector<std::uint16_t> raw(static_cast<std::size_t>(kinect.intrinsics.width) *
                                 static_cast<std::size_t>(kinect.intrinsics.height));
  for (int i = 0; i < renderer.num_frames(); ++i) {
    renderer.render(i, raw);
    const double t = renderer.trajectory().time_s[static_cast<std::size_t>(i)];
    if (auto s = writer->write_depth(raw, t, static_cast<std::uint32_t>(i) * 2000000u); !s) return std::move(s).error();
    if (labels) {
      if (auto s = write_label_image(dir, i, renderer.labels(), kinect.intrinsics, label_bytes); !s) return std::move(s).error();
    }
    if (i == 0 && !spec.preview_png.empty()) {
      const auto img = sim::depth_preview(raw, 0.5, 2.5);
      if (auto s = write_png(spec.preview_png, img, kinect.intrinsics.width, kinect.intrinsics.height, 1); !s) {
        return std::move(s).error();
      }
    }
  }
  if (auto s = writer->finish(); !s) return std::move(s).error();
  return renderer.num_frames();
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

Result<ReconstructionRun> reconstruct_recording(const std::filesystem::path& dir, const pose::FaceModel* pose_model,
                                                std::string* frames_csv) {
  const auto t_start = Clock::now();
  auto src = ReplaySource::open(dir);
  if (!src) return std::move(src).error();
  auto true_poses = read_true_poses(dir, (*src)->num_frames());
  if (!true_poses) return std::move(true_poses).error();
  StageTimer timer((*src)->num_frames());
  const bool tracker_used = pose_model != nullptr;
  int total = 0, fused = 0, lost = 0, no_head = 0, world_frame = -1;
  std::vector<int> lost_runs;  // lengths of the runs of consecutive lost frames
  int lost_run = 0, unfused_run = 0, longest_unfused_run = 0;
  if (frames_csv != nullptr) *frames_csv = "frame,head_found,trusted,fused,quality,reseeded,mask_pixels\n";
  std::vector<Vec3> points, normals;
  std::vector<std::pair<int, Eigen::Isometry3d>> estimates;  // tracked frames (not lost)
  Vec3 pivot_world = Vec3::Zero();
  Eigen::Isometry3d T_cam_head0 = Eigen::Isometry3d::Identity();  // the pose estimate at the world frame (head finder pose)
  double frames_rss_mb = 0.0;
  {
    // The per-frame state (volume, pyramids, frame buffer) lives only while frames come in, so
    // that the surface stage after it reuses that memory (peak RSS = the larger of the two).
    recon::ReconstructorConfig cfg;
    cfg.intrinsics = (*src)->info().intrinsics;
    recon::Reconstructor rec(cfg);
    std::unique_ptr<pose::HeadTracker> tracker;
    if (pose_model != nullptr) {
      pose::HeadTrackerConfig pc;
      pc.intrinsics = cfg.intrinsics;
      tracker = std::make_unique<pose::HeadTracker>(pc, *pose_model);
    }
    double prev_time_s = 0.0;
    std::vector<std::uint16_t> raw(static_cast<std::size_t>(cfg.intrinsics.width) *
                                   static_cast<std::size_t>(cfg.intrinsics.height));
    for (;;) {
      auto meta = (*src)->read(raw);
      if (!meta) return std::move(meta).error();
      if (!meta->has_value()) break;
      ++total;
      timer.start();
      const bool was_initialized = rec.initialized();
      const float dt_s = total == 1 ? 1.0f / 30.0f : static_cast<float>((*meta)->time_s - prev_time_s);
      prev_time_s = (*meta)->time_s;
      pose::GuidedFrame g;
      if (tracker) g = pose::process_guided(rec, *tracker, raw, dt_s > 0.0f ? dt_s : 1.0f / 30.0f, &timer);
      const recon::FrameResult r = tracker ? g.recon : rec.process_frame(raw, &timer);
      fused += r.fused;
      no_head += !r.head_found;
      const bool is_lost = r.head_found && r.quality == recon::TrackQuality::kLost;
      lost += is_lost;
      if (is_lost) {
        ++lost_run;
      } else if (lost_run > 0) {
        lost_runs.push_back(lost_run);
        lost_run = 0;
      }
      if (fused > 0 && !r.fused) {
        longest_unfused_run = std::max(longest_unfused_run, ++unfused_run);
      } else {
        unfused_run = 0;
      }
      if (frames_csv != nullptr) {
        char line[96];
        const bool trusted = tracker ? g.track.filtered.trusted : r.head_found;
        std::snprintf(line, sizeof line, "%d,%d,%d,%d,%s,%d,%d\n", total - 1, r.head_found ? 1 : 0, trusted ? 1 : 0, r.fused ? 1 : 0,
                      r.head_found ? recon::track_quality_name(r.quality) : "none", r.reseeded ? 1 : 0, r.roi_pixels);
        *frames_csv += line;
      }
      if (!was_initialized && rec.initialized()) {
        world_frame = total - 1;
        const pose::Pose& T = g.track.filtered.accepted ? g.track.measurement.T_cam_head : g.track.filtered.T_cam_head;
        T_cam_head0 = T.cast<double>();
      }
      if (r.head_found && r.quality != recon::TrackQuality::kLost) estimates.emplace_back(total - 1, r.T_world_cam.cast<double>());
    }
    timer.finish();
    if (lost_run > 0) lost_runs.push_back(lost_run);
    if (fused == 0) {
      return make_error(ErrorCode::kNumerical, "no head in view in any of the " + std::to_string(total) + " frames");
    }
    rec.extract_points(points, normals);
    pivot_world = rec.volume().centre().cast<double>();
    frames_rss_mb = peak_rss_mb();
  }
  if (points.size() < 1000) {
    return make_error(ErrorCode::kNumerical, "too little surface was fused (" + std::to_string(points.size()) + " points)");
  }
  const auto t_poisson = Clock::now();
  PoissonReconstructor poisson(PoissonConfig{});
  TriMesh closed;
  auto stats = poisson.reconstruct(points, normals, {}, closed);
  if (!stats) return std::move(stats).error();
  const double poisson_ms = ms_since(t_poisson);
  const auto t_trim = Clock::now();
  auto mesh = trim_to_observed(closed, points, TrimParams{});
  if (!mesh) return std::move(mesh).error();
  const double trim_ms = ms_since(t_trim);
  const auto t_smooth = Clock::now();
  smooth_taubin(*mesh);  // marching-tetrahedra facets inflate lengths and areas (smooth_mesh.h)
  const double smooth_ms = ms_since(t_smooth);
  const MeshReport report = check_mesh(*mesh, MeshTopology(*mesh));
  ReconstructionRun run;
  nlohmann::ordered_json& j = run.profile;
  j["frames_total"] = total;
  j["frames_fused"] = fused;
  j["frames_lost"] = lost;
  j["lost_runs"] = lost_runs;
  j["longest_lost_run"] = lost_runs.empty() ? 0 : *std::max_element(lost_runs.begin(), lost_runs.end());
  j["longest_unfused_run"] = longest_unfused_run;
  j["frames_without_head"] = no_head;
  const std::array<std::pair<const char*, recon::Stage>, 4> stages{
      {{"preprocess", recon::Stage::kPreprocess}, {"track", recon::Stage::kTrack},
       {"integrate", recon::Stage::kIntegrate}, {"raycast", recon::Stage::kRaycast}}};
  for (const auto& [name, stage] : stages) {
    j[name] = {{"median_ms", percentile(timer.samples(stage), 0.5)}, {"p95_ms", percentile(timer.samples(stage), 0.95)}};
  }
  if (tracker_used) {
    // raw frame -> head pose, Kalman filter, face + neck mask (algo/pose), before the core
    const auto& h = timer.samples(recon::Stage::kHead);
    j["head"] = {{"median_ms", percentile(h, 0.5)}, {"p95_ms", percentile(h, 0.95)}};
  }
  // frame: the core's four stages (preprocess + track + integrate + raycast) per frame;
  // frame_with_head adds the head stage (--head-finder pose).
  j["frame"] = {{"median_ms", percentile(timer.core_totals(), 0.5)}, {"p95_ms", percentile(timer.core_totals(), 0.95)}};
  if (tracker_used) {
    j["frame_with_head"] = {{"median_ms", percentile(timer.frame_totals(), 0.5)},
                            {"p95_ms", percentile(timer.frame_totals(), 0.95)}};
  }
  j["points"] = points.size();
  j["poisson_ms"] = poisson_ms;
  j["trim_ms"] = trim_ms;
  j["smooth_ms"] = smooth_ms;
  j["mesh"] = {{"vertices", mesh->num_vertices()}, {"faces", mesh->num_faces()}, {"clean_face_mesh", report.is_clean_face_mesh()}};
  if (!true_poses->empty()) {
    j["trajectory"] = trajectory_errors(*true_poses, world_frame, estimates, pivot_world);
    if (tracker_used) j["scan_pose"] = scan_pose_errors(*true_poses, T_cam_head0, estimates);
  }
  j["total_s"] = ms_since(t_start) / 1e3;
  j["frames_peak_rss_mb"] = frames_rss_mb;
  j["peak_rss_mb"] = peak_rss_mb();
  char line[256];
  std::snprintf(line, sizeof line, "%d frames, %d fused, %d lost, %d without a head; %zu points -> %zu vertices (%s)",
                total, fused, lost, no_head, points.size(), mesh->num_vertices(),
                report.is_clean_face_mesh() ? "clean" : "NOT clean");
  run.summary = line;
  run.mesh = std::move(*mesh);
  return run;
}

int reconstruction_exit_status(const Error& e) { return e.code == ErrorCode::kNumerical ? 3 : 2; }

}  // namespace fm::tools
