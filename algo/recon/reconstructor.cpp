#include "algo/recon/reconstructor.h"

namespace fm::recon {

Reconstructor::Reconstructor(const ReconstructorConfig& cfg)
    : cfg_(cfg),
      frame_(cfg.intrinsics, cfg.preprocess),
      volume_(cfg.volume),
      tiles_(cfg.intrinsics.width, cfg.intrinsics.height),
      model_(cfg.intrinsics, cfg.raycast.level),
      icp_ws_(cfg.intrinsics) {}

void Reconstructor::reset() noexcept {
  volume_.reset();
  T_last_ = Pose::Identity();
  T_cam_head_last_ = Pose::Identity();
  has_head_last_ = false;
  initialized_ = false;
  frames_fused_ = 0;
}

namespace {
void notify(StageObserver* observer, Stage stage) noexcept {
  if (observer != nullptr) observer->stage_done(stage);
}
}  // namespace

void Reconstructor::fuse_and_predict(const Pose& T_world_cam, StageObserver* observer) noexcept {
  volume_.integrate(frame_.depth_m(), frame_.intrinsics(0), T_world_cam, tiles_);
  ++frames_fused_;
  notify(observer, Stage::kIntegrate);
  raycast(volume_, T_world_cam, cfg_.raycast, model_, RaycastGuide{frame_.depth_m(), &tiles_});
  notify(observer, Stage::kRaycast);
}

FrameResult Reconstructor::process_frame(std::span<const std::uint16_t> raw, StageObserver* observer) noexcept {
  frame_.convert_raw(raw);  // the ROI tolerates flying pixels; they are tested inside it only
  const HeadRoi roi = find_head_roi(frame_.converted_m(), frame_.intrinsics(0), cfg_.roi);
  if (!roi.found) {
    notify(observer, Stage::kPreprocess);
    return FrameResult{};
  }
  const int kept = frame_.keep_sphere(roi.centre_cam, roi.radius_m);
  frame_.build_levels();
  FrameResult res = process_prepared(HeadGuide{.centre_cam = roi.centre_cam}, observer);
  res.roi_pixels = kept;
  return res;
}

FrameResult Reconstructor::process_prepared(const HeadGuide& guide, StageObserver* observer) noexcept {
  FrameResult res;
  res.T_world_cam = T_last_;
  res.head_found = true;
  (void)frame_.drop_points_below(guide.centre_cam.y() + cfg_.roi.track_below_centre_m);
  notify(observer, Stage::kPreprocess);
  if (!initialized_) {
    if (!guide.trusted) return res;
    volume_.place(guide.centre_cam);  // world = this camera frame
    initialized_ = true;
    T_cam_head_last_ = guide.T_cam_head;
    has_head_last_ = guide.has_pose;
    fuse_and_predict(T_last_, observer);
    res.fused = true;
    res.quality = TrackQuality::kGood;
    return res;
  }
  res.icp = icp_track(cfg_.icp, model_, frame_, T_last_, volume_.centre(), icp_ws_);
  if (res.icp.quality == TrackQuality::kLost && guide.has_pose && has_head_last_) {
    // World is attached to the head: the head moved by M = T_ch_now^-1 T_ch_last seen from the
    // head, so the sensor moved around it by the inverse; T_world_cam = T_last (T_ch_last T_ch_now^-1).
    const Pose seed = T_last_ * (T_cam_head_last_ * guide.T_cam_head.inverse());
    // Association is projective into the model's camera: cast the model from the seed (guided
    // by this frame's depth, as after fusion).
    tiles_.build(frame_.depth_m());
    raycast(volume_, seed, cfg_.raycast, model_, RaycastGuide{frame_.depth_m(), &tiles_});
    res.icp = icp_track(cfg_.icp, model_, frame_, seed, volume_.centre(), icp_ws_);
    res.reseeded = true;
  }
  notify(observer, Stage::kTrack);
  res.quality = res.icp.quality;
  if (res.quality == TrackQuality::kLost) return res;  // (a model cast from the seed serves the next frame as well)
  T_last_ = res.icp.T_world_cam;
  res.T_world_cam = T_last_;
  T_cam_head_last_ = guide.T_cam_head;
  has_head_last_ = guide.has_pose;
  if (guide.trusted && (res.quality == TrackQuality::kGood || cfg_.fuse_poor)) {
    fuse_and_predict(T_last_, observer);
    res.fused = true;
  } else {
    raycast(volume_, T_last_, cfg_.raycast, model_);
    notify(observer, Stage::kRaycast);
  }
  return res;
}

Eigen::Isometry3d Reconstructor::T_head_world() const noexcept {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal();
  T.translation() = -(T.linear() * volume_.centre().cast<double>());
  return T;
}

void Reconstructor::extract_points(std::vector<Vec3>& points, std::vector<Vec3>& normals) const {
  points.clear();
  normals.clear();
  if (!initialized_) return;
  extract_surface_points(volume_, cfg_.surface, T_head_world(), points, normals);
}

}  // namespace fm::recon
