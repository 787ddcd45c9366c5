// Face and neck segmentation (issue 6, point 3; DESIGN.md data flow): the generic face model,
// shaped (its modes' coefficients, from the pose fit), placed by the head pose, its neck
// twisted back towards the shoulders, is projected into the depth image as a sparse mask (each
// model point facing the camera marks a small square, keeping the nearest model depth),
// densified by a morphological closing (dilation then erosion) and a final erosion, and then a
// pixel is kept only where the measured depth agrees with the model's projected depth within a
// band (narrower in front around the eyes, where glasses frames stand): a hand or an object in
// front of the face, the background, the shoulders below the neck (outside the model) and hair
// standing off the skin are dropped. Dropouts of the sensor
// enclosed by kept pixels inside the silhouette are kept (SegmentParams::hole_interior_px).
//
// Output: a mask over the level-0 depth image (uint8, 1 = face or neck, 0 = other), with the
// bounding box of the set pixels. All buffers are sized at construction; segment() allocates
// nothing. Deterministic; not thread-safe (one instance per thread).
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "algo/core/camera.h"
#include "algo/pose/face_model.h"
#include "algo/recon/recon_types.h"

namespace fm::pose {

struct SegmentParams {
  float splat_scale = 0.75f;   // splat half-size = splat_scale * (model spacing in pixels), >= 1 px
  int close_radius_px = 3;     // closing: dilate then erode by this (square structuring element)
  int erode_px = 1;            // then erode the closed mask: the splats and the closing overshoot the
                               // model's outline onto the hair and the shoulders (room scene, five
                               // subjects, shaped model: erode 0: precision down to 0.965)
  // Measured depth may be band_front_m nearer than the model or band_back_m farther (the
  // generic model is not the person). The front band is wide because the pose fit sits behind
  // what stands out of the model (HeadPoseParams::near_occluder_m): a prominent nose (with
  // 15 mm the mask cut the foreign family's).
  float band_front_m = 0.030f;
  float band_back_m = 0.030f;
  // Around the eyes the front band is narrow: a glasses frame's rims stand 4-14 mm in front of
  // the skin (more over the eye openings) and, fused, they carry the eye landmarks (issue 14:
  // 16 of 37 foreign heads wear them; with the rule alone, trusted but over the limits 9 scans,
  // with the eye band 5; docs/pose.md "Glasses"). The eye band: model points
  // eye_band_above_tip_m above the model's nose tip, at least eye_band_min_abs_x_m off the
  // midline (the nose's bridge and dorsum stand out of the generic model more than that in
  // front; the eyes, lids and brows do not). 0: no eye band.
  float eye_band_front_m = 0.006f;
  std::array<float, 2> eye_band_above_tip_m{0.018f, 0.070f};
  float eye_band_min_abs_x_m = 0.012f;
  // The neck's band behind the model is wider: where the neck lies behind the face varies
  // between people far more than the face's shape does. Measured on the foreign family (never
  // trained on): its front 55-75 mm behind the chin; with the face's 30 mm band the mask lost
  // the neck and the shelf under the chin, and on 6 of 37 heads a measurement sphere reached
  // the cut (scan refused); with 60 mm none. Nothing to drop lies that close behind the neck:
  // the shoulders are outside the model, a chair back behind them (room scene: precision
  // 0.9987 either way).
  float neck_band_back_m = 0.060f;
  // A pixel without a measured depth (a dropout of the sensor) is kept iff it lies
  // hole_interior_px inside the model's silhouette (nothing contradicts the model there) and
  // the kept pixels enclose it (inside their closing by hole_close_px): near the outline the
  // dropouts are the sensor's shadow on the background or the hair. -1: never. Measured (five
  // subjects, +-40 and +-60 deg): the enclosure test took precision from 0.979 to >= 0.983.
  int hole_interior_px = 1;
  int hole_close_px = 5;
  bool include_neck = true;
  // The neck twists: rigid with the head down to neck_head_below_chin_m below the chin, with
  // the torso from neck_torso_below_chin_m on, blended in between (smoothstep weight w: a neck
  // point sits at w x (head pose) + (1 - w) x (torso pose)). The torso is taken as the head
  // turned back by its yaw (relative to facing the camera) about the top of the neck,
  // pivot_below_chin_m below and pivot_behind_chin_m behind the chin: the protocol turns the
  // head, not the body. Measured (room scene, +-40 deg): the rigid neck misses a band of
  // several pixels where the neck meets the shoulders on the side turned away.
  bool neck_twist = true;
  float neck_head_below_chin_m = 0.02f;
  float neck_torso_below_chin_m = 0.11f;
  float pivot_below_chin_m = 0.01f;
  float pivot_behind_chin_m = 0.10f;
};

struct SegmentResult {
  int pixels = 0;            // mask pixels set
  int model_pixels = 0;      // pixels of the densified model projection (before the depth test)
  recon::PixelBox box;       // bounding box of the set pixels (empty if none)
};

class FaceSegmenter {
 public:
  FaceSegmenter(const Intrinsics& intr, const FaceModel& model, const SegmentParams& p = {});

  // depth_m: level-0 depth (metres, 0 = invalid), width*height. Pre: size matches (FM_ASSERT).
  // scale: of the model, as the pose fit found it (p_cam = T_cam_head * (scale * p_model)).
  // shape: of the model's modes, as the pose fit found it (the mean if all zero).
  // keep_dropouts: keep the pixels without a depth inside the silhouette (hole_interior_px);
  // the caller passes false when the pose was not measured in this frame (coasting: an
  // occluder may cover the face, and its dropouts would pass for the face's).
  SegmentResult segment(std::span<const float> depth_m, const Pose& T_cam_head, float scale = 1.0f,
                        const ShapeCoeffs& shape = {}, bool keep_dropouts = true) noexcept;

  // Empties the mask (a frame without a pose).
  void clear() noexcept;

  // mask()'s values: 0 outside; the face and neck; the scalp's strip (FaceRegion::kScalp: fused,
  // not tracked).
  static constexpr std::uint8_t kMaskFace = 1, kMaskScalp = 2;
  std::span<const std::uint8_t> mask() const noexcept { return mask_; }
  // The densified model depth (metres, 0 = outside the model), for diagnostics.
  std::span<const float> model_depth() const noexcept { return zbuf_; }
  int width() const noexcept { return li_.width; }
  int height() const noexcept { return li_.height; }

 private:
  void clear_box(const recon::PixelBox& b) noexcept;
  // Dilation (dilate) or erosion of buf inside b by a (2r+1)^2 square, in place (tmp_ as scratch).
  void morph(std::vector<std::uint8_t>& buf, const recon::PixelBox& b, int r, bool dilate) noexcept;
  void fill_depth(const recon::PixelBox& b, int r) noexcept;

  SegmentParams p_;
  recon::LevelIntrinsics li_;
  std::vector<Vec3f> points_, normals_;
  int num_modes_ = 0;
  std::vector<Vec3f> modes_;  // mode k of point i at [k * points_.size() + i]
  std::vector<float> head_weight_;  // 1: moves with the head; 0: with the torso (neck_twist)
  Vec3f pivot_ = Vec3f::Zero();     // head frame
  float spacing_m_;
  std::vector<std::uint8_t> mask_, tmp_, inner_, closed_;
  std::vector<float> zbuf_, ztmp_;
  // The depth band a model point sets (SegmentParams): the face's, the neck's, the eyes'.
  enum Band : std::uint8_t { kFaceBand = 0, kNeckBand = 1, kEyeBand = 2, kScalpBand = 3 };
  std::vector<std::uint8_t> zband_, zband_tmp_;  // per pixel: the Band of zbuf_'s model point
  std::vector<std::uint8_t> band_;               // per model point: its Band
  recon::PixelBox last_box_;  // the region written by the previous call (cleared first)
};

}  // namespace fm::pose
