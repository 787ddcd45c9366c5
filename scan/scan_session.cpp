#include "scan/scan_session.h"

#include <algorithm>
#include <chrono>
#include <cstdio>

#include "algo/core/assert.h"
#include "algo/mesh/mesh_topology.h"

namespace fm::scan {
namespace {

using Clock = std::chrono::steady_clock;

double ms_between(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double, std::milli>(b - a).count(); }
double ms_since(Clock::time_point t0) { return ms_between(t0, Clock::now()); }

// The head frame is diag(1, -1, -1) of the first fused frame's camera (recon::Reconstructor):
// gravity there is g_h = diag(1, -1, -1) g_cam; the smallest rotation taking it to -y makes the
// mesh's +y up (a pure pitch for a sensor tilted up or down, no yaw).
void level_by_gravity(const Vec3& gravity_cam, std::vector<Vec3>& points, std::vector<Vec3>& normals) {
  const Vec3 g_h(gravity_cam.x(), -gravity_cam.y(), -gravity_cam.z());
  const Eigen::Matrix3d R = Eigen::Quaterniond::FromTwoVectors(g_h.normalized(), Vec3(0.0, -1.0, 0.0)).toRotationMatrix();
  for (Vec3& p : points) p = R * p;
  for (Vec3& n : normals) n = R * n;
}

ScanConfig complete(ScanConfig cfg) {
  cfg.recon.intrinsics = cfg.intrinsics;
  cfg.recon.preprocess.encoding = cfg.encoding;
  cfg.tracker.intrinsics = cfg.intrinsics;
  return cfg;
}

}  // namespace

// Times the stages of each frame into the session's preallocated samples: the clock lives
// here, not in algo. A frame's total is the time from begin() to its last stage; the core's
// total leaves out the head stage.
class ScanSession::Timer final : public recon::StageObserver {
 public:
  explicit Timer(StageSamples& s) : s_(s) {}
  void begin() noexcept {
    frame_start_ = last_ = Clock::now();
    head_ms_ = 0.0;
  }
  void end() noexcept {
    const double total = ms_between(frame_start_, last_);
    if (s_.frame_ms.size() < s_.frame_ms.capacity()) {
      s_.frame_ms.push_back(total);
      s_.core_ms.push_back(total - head_ms_);
    }
  }
  void stage_done(recon::Stage stage) noexcept override {
    const auto now = Clock::now();
    const double ms = ms_between(last_, now);
    auto& v = s_.stage_ms[static_cast<std::size_t>(stage)];
    if (v.size() < v.capacity()) v.push_back(ms);
    if (stage == recon::Stage::kHead) head_ms_ += ms;
    last_ = now;
    if (extra != nullptr) extra->stage_done(stage);
  }

  recon::StageObserver* extra = nullptr;  // set_stage_observer()

 private:
  StageSamples& s_;
  Clock::time_point last_, frame_start_;
  double head_ms_ = 0.0;
};

ScanSession::ScanSession(const ScanConfig& cfg, const ScanModels& models)
    : cfg_(complete(cfg)), models_(models), rec_(cfg_.recon), poisson_(cfg_.poisson) {
  FM_ASSERT(cfg_.max_frames > 0, "a scan needs room for at least one frame");
  FM_ASSERT(cfg_.head_finder != HeadFinder::kPose || models_.face != nullptr, "the pose head finder needs a face model");
  if (cfg_.head_finder == HeadFinder::kPose) tracker_ = std::make_unique<pose::HeadTracker>(cfg_.tracker, *models_.face);
  timer_ = std::make_unique<Timer>(samples_);
  const auto n = static_cast<std::size_t>(cfg_.max_frames);
  records_.reserve(n);
  for (auto& v : samples_.stage_ms) v.reserve(n);
  samples_.frame_ms.reserve(n);
  samples_.core_ms.reserve(n);
  points_.reserve(cfg_.poisson.max_points);
  normals_.reserve(cfg_.poisson.max_points);
  ignored_.index = -1;
}

ScanSession::~ScanSession() = default;

void ScanSession::set_stage_observer(recon::StageObserver* observer) noexcept { timer_->extra = observer; }

void ScanSession::start(std::optional<Vec3> gravity_cam) noexcept {
  gravity_cam_ = gravity_cam;
  rec_.reset();
  if (tracker_) tracker_->reset();
  records_.clear();
  for (auto& v : samples_.stage_ms) v.clear();
  samples_.frame_ms.clear();
  samples_.core_ms.clear();
  points_.clear();
  normals_.clear();
  topo_.reset();
  prev_time_s_ = 0.0;
  fused_ = 0;
  first_fused_ = first_head_ = world_frame_ = -1;
  T_cam_head0_ = Eigen::Isometry3d::Identity();
  volume_centre_ = Vec3::Zero();
}

const FrameRecord& ScanSession::push(std::span<const std::uint16_t> samples, double time_s) noexcept {
  if (records_.size() >= records_.capacity()) return ignored_;
  const int index = frames_pushed();
  timer_->begin();
  const bool was_initialized = rec_.initialized();
  float dt_s = index == 0 ? 1.0f / 30.0f : static_cast<float>(time_s - prev_time_s_);
  if (!(dt_s > 0.0f)) dt_s = 1.0f / 30.0f;
  prev_time_s_ = time_s;
  pose::GuidedFrame g;
  if (tracker_) g = pose::process_guided(rec_, *tracker_, samples, dt_s, timer_.get());
  const recon::FrameResult r = tracker_ ? g.recon : rec_.process_frame(samples, timer_.get());
  timer_->end();

  FrameRecord rec;
  rec.index = index;
  rec.time_s = time_s;
  rec.head_found = r.head_found;
  rec.trusted = tracker_ ? g.track.filtered.trusted : r.head_found;
  rec.fused = r.fused;
  rec.reseeded = r.reseeded;
  rec.quality = r.quality;
  rec.tracked = r.head_found && r.quality != recon::TrackQuality::kLost;
  rec.mask_pixels = r.roi_pixels;
  rec.T_world_cam = r.T_world_cam;
  if (tracker_ && g.track.filtered.state != pose::FilterState::kLost) {
    rec.pose_valid = true;
    rec.pose_measured = g.track.filtered.accepted;
    rec.T_cam_head = g.track.filtered.accepted ? g.track.measurement.T_cam_head : g.track.filtered.T_cam_head;
  }
  if (r.head_found && first_head_ < 0) first_head_ = index;
  if (r.fused) {
    ++fused_;
    if (first_fused_ < 0) first_fused_ = index;
  }
  if (!was_initialized && rec_.initialized()) {
    world_frame_ = index;
    T_cam_head0_ = rec.T_cam_head.cast<double>();
  }
  records_.push_back(rec);
  return records_.back();
}

FrameSummary ScanSession::frame_summary() const {
  FrameSummary s;
  int lost_run = 0, unfused_run = 0;
  for (const FrameRecord& r : records_) {
    ++s.total;
    s.fused += r.fused;
    s.without_head += !r.head_found;
    const bool is_lost = r.head_found && r.quality == recon::TrackQuality::kLost;
    s.lost += is_lost;
    if (is_lost) {
      ++lost_run;
    } else if (lost_run > 0) {
      s.lost_runs.push_back(lost_run);
      lost_run = 0;
    }
    if (first_fused_ >= 0 && r.index > first_fused_ && !r.fused) {
      s.longest_unfused_run = std::max(s.longest_unfused_run, ++unfused_run);
    } else {
      unfused_run = 0;
    }
  }
  if (lost_run > 0) s.lost_runs.push_back(lost_run);
  s.longest_lost_run = s.lost_runs.empty() ? 0 : *std::max_element(s.lost_runs.begin(), s.lost_runs.end());
  s.frames_with_head_span = first_head_ < 0 ? 0 : s.total - first_head_;
  return s;
}

Vec3 ScanSession::volume_centre_world() const noexcept { return rec_.volume().centre().cast<double>(); }

Result<SurfaceReport> ScanSession::build_surface() {
  mesh_.vertices.clear();
  mesh_.faces.clear();
  topo_.reset();
  if (fused_ == 0) {
    return make_error(ErrorCode::kNumerical, "no head in view in any of the " + std::to_string(frames_pushed()) + " frames");
  }
  rec_.extract_points(points_, normals_);
  if (gravity_cam_) level_by_gravity(*gravity_cam_, points_, normals_);
  if (points_.size() < 1000) {
    return make_error(ErrorCode::kNumerical, "too little surface was fused (" + std::to_string(points_.size()) + " points)");
  }
  SurfaceReport rep;
  rep.points = points_.size();
  const auto t_poisson = Clock::now();
  auto stats = poisson_.reconstruct(points_, normals_, {}, closed_);
  poisson_.release_grids();  // idle until the next scan: not resident during trim, fit, measurements
  if (!stats) return std::move(stats).error();
  rep.poisson_ms = ms_since(t_poisson);
  const auto t_trim = Clock::now();
  auto trimmed = trim_to_observed(closed_, points_, cfg_.trim, topo_);
  if (!trimmed) return std::move(trimmed).error();
  rep.trim_ms = ms_since(t_trim);
  const auto t_smooth = Clock::now();
  smooth_taubin(*trimmed, *topo_, cfg_.smooth);  // marching-tetrahedra facets inflate lengths and areas (smooth_mesh.h)
  rep.smooth_ms = ms_since(t_smooth);
  rep.mesh = check_mesh(*trimmed, *topo_);
  mesh_ = std::move(*trimmed);
  return rep;
}

ScanVerdict ScanSession::label_and_measure() {
  FM_ASSERT(models_.shape != nullptr, "label_and_measure needs a shape model");
  ScanVerdict v;
  const FrameSummary frames = frame_summary();
  if (auto d = fused_doubt(frames.fused, frames.frames_with_head_span, cfg_.trust); !d.empty()) v.reasons.push_back(std::move(d));
  const auto t_fit = Clock::now();
  auto fit = fit_landmarks(*models_.shape, mesh_, cfg_.fit, cfg_.trust);
  v.fit_ms = ms_since(t_fit);
  if (fit) {
    const auto d = fit_doubts(*fit, cfg_.trust);
    v.reasons.insert(v.reasons.end(), d.begin(), d.end());
    v.fit = std::move(*fit);
  } else {
    v.reasons.push_back(fit.error().message);
  }
  if (v.reasons.empty()) {
    const auto t_measure = Clock::now();
    // The trim's topology of mesh_ (build_surface; mesh_ is read-only to callers).
    std::optional<FaceMeasurer> measurer;
    if (topo_) {
      measurer.emplace(mesh_, std::move(*topo_));
    } else {
      measurer.emplace(mesh_);
    }
    topo_.reset();
    auto m = measurer->measure(v.fit->on_target, cfg_.measure);
    v.measure_ms = ms_since(t_measure);
    if (m) {
      v.measurements = std::move(*m);
    } else {
      v.reasons.push_back(m.error().message);
    }
  }
  topo_.reset();
  v.trusted = v.reasons.empty();
  if (v.measurements) v.ab_reason = ab_doubt(*v.measurements);
  v.ab_trusted = v.trusted && v.ab_reason.empty();
  return v;
}

}  // namespace fm::scan
