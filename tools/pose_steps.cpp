#include "tools/pose_steps.h"
#include "tools/percentile.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <vector>

#include <CLI/CLI.hpp>

#include "algo/pose/head_tracker.h"
#include "algo/recon/preprocess.h"
#include "drivers/depth/fakenect_recording.h"
#include "sim/head_generator.h"
#include "sim/labels.h"
#include "scan/model_files.h"
#include "storage/files/face_model_file.h"
#include "storage/files/pgm_image.h"
#include "tools/csv_table.h"
#include "tools/pipeline_steps.h"

namespace fm::tools {
namespace {

using Clock = std::chrono::steady_clock;
constexpr double kRadToDeg = 180.0 / std::numbers::pi;

nlohmann::ordered_json stats(const std::vector<double>& v) {
  return {{"n", v.size()}, {"median", percentile(v, 0.5)}, {"p95", percentile(v, 0.95)}};
}

// groundtruth/frames.csv head_visible column, or empty when absent.
Result<std::vector<int>> read_visible(const std::filesystem::path& dir, std::size_t frames) {
  const std::filesystem::path path = dir / "groundtruth" / "frames.csv";
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return std::vector<int>{};
  auto table = read_csv_table(path.string());
  if (!table) return std::move(table).error();
  auto col = table->numeric_column("head_visible");
  if (!col) return std::move(col).error();
  if (static_cast<std::size_t>(col->size()) != frames) {
    return make_error(ErrorCode::kParse, path.string() + ": " + std::to_string(col->size()) + " rows for " + std::to_string(frames) + " frames");
  }
  std::vector<int> v(frames);
  for (std::size_t i = 0; i < frames; ++i) v[i] = (*col)[static_cast<Eigen::Index>(i)] != 0.0 ? 1 : 0;
  return v;
}

struct AngleErrors {
  std::vector<double> yaw, pitch, roll, centre_mm;
  void add(const pose::Pose& est, const Eigen::Isometry3d& truth) {
    const pose::PoseAngles a = pose::pose_angles(est.linear());
    const pose::PoseAngles t = pose::pose_angles(truth.linear().cast<float>());
    yaw.push_back(std::fabs(pose::angle_difference(a.yaw, t.yaw)) * kRadToDeg);
    pitch.push_back(std::fabs(pose::angle_difference(a.pitch, t.pitch)) * kRadToDeg);
    roll.push_back(std::fabs(pose::angle_difference(a.roll, t.roll)) * kRadToDeg);
    centre_mm.push_back((est.translation().cast<double>() - truth.translation()).norm() * 1e3);
  }
  nlohmann::ordered_json json() const {
    return {{"yaw_deg", stats(yaw)}, {"pitch_deg", stats(pitch)}, {"roll_deg", stats(roll)}, {"centre_mm", stats(centre_mm)}};
  }
};

}  // namespace

Result<pose::FaceModel> face_model_from_ssm(const ssm::ShapeModel& m) {
  // Regions from the generator's template (the SSM's points are template vertices): face and
  // neck kept, hair (the forehead above the hairline) dropped. A model from other meshes (its
  // template vertices beyond the generator's) falls back to the chin-height split.
  const std::span<const sim::PixelLabel> labels = sim::template_vertex_regions();
  bool generator_template = true;
  for (const VertexId v : m.template_vertex) generator_template = generator_template && v >= 0 && static_cast<std::size_t>(v) < labels.size();
  std::vector<Vec3> pts;
  std::vector<pose::FaceRegion> regions;
  for (std::int32_t i = 0; i < m.num_surface_points; ++i) {
    const Vec3 p = m.mean.segment<3>(3 * i);
    if (generator_template) {
      const sim::PixelLabel l = labels[static_cast<std::size_t>(m.template_vertex[static_cast<std::size_t>(i)])];
      if (l != sim::PixelLabel::kFace && l != sim::PixelLabel::kNeck) continue;
      regions.push_back(l == sim::PixelLabel::kFace ? pose::FaceRegion::kFace : pose::FaceRegion::kNeck);
    }
    pts.push_back(p);
  }
  const Vec3 chin = m.mean.segment<3>(3 * (m.num_surface_points + 3));
  return pose::make_face_model(pts, chin, regions);
}

Result<PoseRun> run_pose_recording(const std::filesystem::path& dir, const pose::FaceModel& model, std::string* frames_csv,
                                   const ReplayOptions& replay) {
  auto src = ReplaySource::open(dir, replay);
  if (!src) return std::move(src).error();
  if (const std::string n = recording_notice((*src)->report(), (*src)->info().intrinsics); !n.empty()) {
    std::fprintf(stderr, "facemorph: %s\n", n.c_str());
  }
  const std::size_t frames = (*src)->num_frames();
  // Ground truth is per listed depth frame; a skipped frame keeps its row (FrameMeta::source_index).
  const auto listed = static_cast<std::size_t>((*src)->report().depth_listed);
  auto truth = read_true_poses(dir, listed);
  if (!truth) return std::move(truth).error();
  auto visible = read_visible(dir, listed);
  if (!visible) return std::move(visible).error();
  const Intrinsics intr = (*src)->info().intrinsics;
  recon::PreprocessParams pre;
  pre.encoding = (*src)->info().encoding;  // disparity or millimetres, as the recording says
  recon::FramePyramid pyr(intr, pre);
  pose::HeadTrackerConfig cfg;
  cfg.intrinsics = intr;
  pose::HeadTracker tracker(cfg, model);
  std::vector<std::uint16_t> raw(static_cast<std::size_t>(intr.width) * static_cast<std::size_t>(intr.height));
  const std::filesystem::path labels_dir = dir / "groundtruth" / "labels";
  std::error_code ec;
  const bool have_labels = std::filesystem::is_directory(labels_dir, ec);

  AngleErrors meas_err, filt_err;
  std::vector<double> track_ms, preprocess_ms;
  int visible_frames = 0, detected = 0, trusted_visible = 0, reported_visible = 0, empty_frames = 0, false_detections = 0, false_trusted = 0;
  int rejected = 0, label_frames = 0;
  long long tp = 0, fp = 0, fn = 0;
  long long fn_measured = 0;  // missed face/neck pixels where the sensor measured a depth
  std::array<long long, 8> fp_by_label{};
  double prev_t = 0;
  for (std::size_t n = 0; n < frames; ++n) {
    auto meta = (*src)->read(raw);
    if (!meta) return std::move(meta).error();
    if (!*meta) break;
    const auto k = static_cast<std::size_t>((*meta)->source_index);
    const float dt = n == 0 ? 1.0f / 30.0f : static_cast<float>((*meta)->time_s - prev_t);
    prev_t = (*meta)->time_s;
    const auto t0 = Clock::now();
    pyr.load_raw(raw);
    const auto t1 = Clock::now();
    const pose::HeadTrackResult r = tracker.process(pyr, dt > 0 ? dt : 1.0f / 30.0f);
    const auto t2 = Clock::now();
    preprocess_ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
    track_ms.push_back(std::chrono::duration<double, std::milli>(t2 - t1).count());
    if (frames_csv != nullptr) {
      if (n == 0) *frames_csv = "frame,candidate,found,state,trusted,rms_mm,inlier_share,free_space_share,yaw_deg,pitch_deg,roll_deg,x_m,y_m,z_m,mask_pixels\n";
      char line[320];
      const pose::Vec3f t = r.filtered.T_cam_head.translation();
      std::snprintf(line, sizeof line, "%zu,%d,%d,%s,%d,%.3f,%.3f,%.3f,%.2f,%.2f,%.2f,%.4f,%.4f,%.4f,%d\n", k, r.candidate ? 1 : 0,
                    r.measurement.found ? 1 : 0, pose::filter_state_name(r.filtered.state), r.filtered.trusted ? 1 : 0,
                    r.measurement.rms_m * 1e3, r.measurement.inlier_share, r.measurement.free_space_share,
                    r.filtered.angles.yaw * kRadToDeg, r.filtered.angles.pitch * kRadToDeg, r.filtered.angles.roll * kRadToDeg,
                    t.x(), t.y(), t.z(), r.segment.pixels);
      *frames_csv += line;
    }
    const bool is_visible = visible->empty() ? !truth->empty() : (*visible)[k] != 0;
    if (r.filtered.rejected) ++rejected;
    if (is_visible) {
      ++visible_frames;
      if (r.measurement.found) ++detected;
      if (r.filtered.trusted) ++trusted_visible;
      if (r.filtered.state != pose::FilterState::kLost) ++reported_visible;
      if (!truth->empty()) {
        if (r.measurement.found) meas_err.add(r.measurement.T_cam_head, (*truth)[k]);
        if (r.filtered.trusted) filt_err.add(r.filtered.T_cam_head, (*truth)[k]);
      }
    } else if (!visible->empty()) {
      ++empty_frames;
      if (r.measurement.found) ++false_detections;
      if (r.filtered.trusted) ++false_trusted;
    }
    if (have_labels) {
      char name[32];
      std::snprintf(name, sizeof name, "%04zu.pgm", k);
      const std::filesystem::path lp = labels_dir / name;
      if (!std::filesystem::exists(lp, ec)) continue;
      auto img = read_pgm8(lp);
      if (!img) return std::move(img).error();
      if (img->width != intr.width || img->height != intr.height) {
        return make_error(ErrorCode::kParse, lp.string() + ": label image size differs from the depth image");
      }
      ++label_frames;
      const std::span<const std::uint8_t> mask = tracker.mask();
      for (std::size_t i = 0; i < mask.size(); ++i) {
        if (mask[i] == pose::FaceSegmenter::kMaskScalp) continue;  // the scalp's strip: fused by design, neither face nor an error
        const bool truth_fn = img->pixels[i] == 1 || img->pixels[i] == 2;  // kFace | kNeck
        const bool m = mask[i] != 0;
        tp += m && truth_fn;
        fp += m && !truth_fn;
        if (m && !truth_fn) ++fp_by_label[std::min<std::size_t>(img->pixels[i], 7)];
        fn += !m && truth_fn;
        fn_measured += !m && truth_fn && pyr.converted_m()[i] > 0.0f;
      }
    }
  }
  PoseRun run;
  auto& j = run.report;
  j["frames"] = frames;
  j["visible_frames"] = visible_frames;
  j["detection_rate"] = visible_frames > 0 ? static_cast<double>(detected) / visible_frames : 0.0;
  j["reported_rate"] = visible_frames > 0 ? static_cast<double>(reported_visible) / visible_frames : 0.0;
  j["trusted_rate"] = visible_frames > 0 ? static_cast<double>(trusted_visible) / visible_frames : 0.0;
  j["empty_frames"] = empty_frames;
  j["false_detections"] = false_detections;
  j["false_trusted"] = false_trusted;
  j["gate_rejections"] = rejected;
  if (!truth->empty()) {
    j["measurement_errors"] = meas_err.json();
    j["filtered_errors"] = filt_err.json();
  }
  if (label_frames > 0) {
    j["segmentation"] = {{"frames", label_frames},
                         {"precision", tp + fp > 0 ? static_cast<double>(tp) / static_cast<double>(tp + fp) : 0.0},
                         {"recall", tp + fn > 0 ? static_cast<double>(tp) / static_cast<double>(tp + fn) : 0.0},
                         // Over the face/neck pixels with a measured depth: a depth-only mask cannot
                         // hold a pixel the sensor left empty (dropout, projector shadow, grazing).
                         {"recall_measured", tp + fn_measured > 0 ? static_cast<double>(tp) / static_cast<double>(tp + fn_measured) : 0.0},
                         {"false_positive_pixels", {{"background", fp_by_label[0]}, {"hair", fp_by_label[3]},
                                                    {"torso", fp_by_label[4]}, {"other", fp_by_label[5]}}}};
  }
  j["timing_ms"] = {{"pose_kalman_segmentation", stats(track_ms)}, {"load_raw", stats(preprocess_ms)}};
  char buf[512];
  std::snprintf(buf, sizeof buf, "%zu frames, head measured in %d of %d visible (%.1f %%), reported (tracking or coasting) %.1f %%, trusted %.1f %%, false detections %d of %d empty",
                frames, detected, visible_frames, visible_frames > 0 ? 100.0 * detected / visible_frames : 0.0,
                visible_frames > 0 ? 100.0 * reported_visible / visible_frames : 0.0,
                visible_frames > 0 ? 100.0 * trusted_visible / visible_frames : 0.0, false_detections, empty_frames);
  run.summary = buf;
  if (!truth->empty()) {
    std::snprintf(buf, sizeof buf, "\nfiltered error median/p95: yaw %.2f/%.2f deg, pitch %.2f/%.2f deg, roll %.2f/%.2f deg, centre %.1f/%.1f mm",
                  percentile(filt_err.yaw, 0.5), percentile(filt_err.yaw, 0.95), percentile(filt_err.pitch, 0.5),
                  percentile(filt_err.pitch, 0.95), percentile(filt_err.roll, 0.5), percentile(filt_err.roll, 0.95),
                  percentile(filt_err.centre_mm, 0.5), percentile(filt_err.centre_mm, 0.95));
    run.summary += buf;
    std::snprintf(buf, sizeof buf, "\nmeasured error median/p95: yaw %.2f/%.2f deg, pitch %.2f/%.2f deg, roll %.2f/%.2f deg, centre %.1f/%.1f mm",
                  percentile(meas_err.yaw, 0.5), percentile(meas_err.yaw, 0.95), percentile(meas_err.pitch, 0.5),
                  percentile(meas_err.pitch, 0.95), percentile(meas_err.roll, 0.5), percentile(meas_err.roll, 0.95),
                  percentile(meas_err.centre_mm, 0.5), percentile(meas_err.centre_mm, 0.95));
    run.summary += buf;
  }
  if (label_frames > 0) {
    std::snprintf(buf, sizeof buf, "\nsegmentation face+neck over %d frames: precision %.3f, recall %.3f (%.3f of the pixels with a depth)",
                  label_frames, j["segmentation"]["precision"].get<double>(), j["segmentation"]["recall"].get<double>(),
                  j["segmentation"]["recall_measured"].get<double>());
    run.summary += buf;
  }
  std::snprintf(buf, sizeof buf, "\npose+kalman+segmentation per frame: median %.2f ms, p95 %.2f ms (load_raw median %.2f ms)",
                percentile(track_ms, 0.5), percentile(track_ms, 0.95), percentile(preprocess_ms, 0.5));
  run.summary += buf;
  return run;
}

void add_head_finder_options(CLI::App& sub, HeadFinderOptions& o) {
  sub.add_option("--head-finder", o.finder,
                 "pose: head pose + Kalman filter + face/neck mask (a real room); roi: the nearest-blob "
                 "sphere (a plain wall behind)")
      ->check(CLI::IsMember({"pose", "roi"}))
      ->capture_default_str();
  sub.add_option("--pose-model", o.pose_model,
                 std::string("generic face model for --head-finder pose (default: $") + scan::kFaceModelEnv + ", then next to the binary)");
}

Result<std::optional<pose::FaceModel>> head_finder_model(const HeadFinderOptions& o) {
  if (o.finder == "roi") return std::optional<pose::FaceModel>{};
  auto m = scan::load_face_model(o.pose_model);
  if (!m) return std::move(m).error();
  return std::optional<pose::FaceModel>(std::move(m->model));
}

}  // namespace fm::tools
