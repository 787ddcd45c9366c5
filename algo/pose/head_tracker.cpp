#include "algo/pose/head_tracker.h"

namespace fm::pose {

HeadTracker::HeadTracker(const HeadTrackerConfig& cfg, const FaceModel& model)
    : cfg_(cfg), estimator_(model, cfg.pose), filter_(cfg.filter), segmenter_(cfg.intrinsics, model, cfg.segment) {}

HeadTrackResult HeadTracker::process(recon::FramePyramid& frame, float dt_s) noexcept {
  HeadTrackResult out;
  const bool tracking = filter_.tracking();
  const Pose prior = tracking ? filter_.predict_pose(dt_s) : Pose::Identity();
  // The whole frame's flying pixels only when a head must be looked for in it; the candidate's
  // sphere is then kept with its own flying pixels dropped (keep_sphere: exactly the whole pass
  // and the crop, at a fraction of the cost while tracking; issue 19).
  if (!tracking) (void)frame.drop_flying_pixels();
  const recon::HeadRoi roi = tracking ? recon::HeadRoi{} : recon::find_head_roi(frame.depth_m(), frame.intrinsics(0), cfg_.roi);
  if (tracking || roi.found) {
    out.candidate = true;
    const Vec3f centre = tracking ? Vec3f(prior.translation()) : roi.centre_cam;
    (void)frame.keep_sphere(centre, cfg_.crop_radius_m);
    frame.build_levels();
    const recon::PointNormalMap& map = frame.map(cfg_.pose_level);
    const recon::LevelIntrinsics& li = frame.intrinsics(cfg_.pose_level);
    const SensorDepth sensor{frame.converted_m(), frame.intrinsics(0)};
    if (tracking) {
      ShapeCoeffs mean_shape;
      if (shape_n_ > 0) {
        for (std::size_t k = 0; k < mean_shape.b.size(); ++k) mean_shape.b[k] = shape_sum_.b[k] / static_cast<float>(shape_n_);
      }
      out.measurement = estimator_.refine(map, li, prior, scale_, -1, mean_shape, shape_n_ < cfg_.shape_frames, &sensor);
      if (!out.measurement.found) out.measurement = estimator_.estimate(map, li, centre, &sensor);
    } else {
      out.measurement = estimator_.estimate(map, li, centre, &sensor);
    }
  }
  out.filtered = filter_.step(out.measurement.found ? &out.measurement.T_cam_head : nullptr, dt_s);
  if (out.filtered.state != FilterState::kLost) {
    if (out.filtered.accepted) {
      scale_ = out.measurement.scale;
      shape_ = out.measurement.shape;
      if (out.measurement.shape_fitted) {
        for (std::size_t k = 0; k < shape_sum_.b.size(); ++k) shape_sum_.b[k] += shape_.b[k];
        ++shape_n_;
      }
    }
    const Pose& T = out.filtered.accepted ? out.measurement.T_cam_head : out.filtered.T_cam_head;
    out.segment = segmenter_.segment(frame.depth_m(), T, scale_, shape_, out.filtered.accepted);
    out.segmented = true;
  } else {
    segmenter_.clear();
    shape_sum_ = ShapeCoeffs{};  // the next track may be somebody else
    shape_n_ = 0;
  }
  return out;
}

GuidedFrame process_guided(recon::Reconstructor& rec, HeadTracker& tracker, std::span<const std::uint16_t> raw,
                           float dt_s, recon::StageObserver* observer) noexcept {
  GuidedFrame out;
  recon::FramePyramid& frame = rec.frame_to_prepare();
  frame.convert_raw(raw);
  out.track = tracker.process(frame, dt_s);
  if (observer != nullptr) observer->stage_done(recon::Stage::kHead);
  if (out.track.filtered.state == FilterState::kLost) return out;
  if (out.track.segmented && out.track.segment.pixels > 0) {
    (void)frame.keep_mask(tracker.mask());
    frame.build_levels();
    // The scalp's strip (FaceRegion::kScalp) is fused, not tracked: hair moves and the sensor
    // sees it poorly, but the measurements' disks reach it on large heads.
    (void)frame.drop_points_masked(tracker.mask(), FaceSegmenter::kMaskScalp);
  }
  recon::HeadGuide guide;
  const bool measured = out.track.filtered.accepted;
  guide.T_cam_head = measured ? out.track.measurement.T_cam_head : out.track.filtered.T_cam_head;
  guide.centre_cam = guide.T_cam_head.translation();
  // Not fused: a frame whose measured face is partly hidden (a hand passing: its edge and the
  // smaller visible face make a poor frame to fuse; measured: a hole in one mesh of five).
  const bool hidden = measured && out.track.measurement.occluded_share > tracker.config().max_fused_occluded_share;
  guide.trusted = out.track.filtered.trusted && !hidden;
  guide.has_pose = measured;
  out.recon = rec.process_prepared(guide, observer);
  out.recon.roi_pixels = out.track.segment.pixels;
  return out;
}

}  // namespace fm::pose
