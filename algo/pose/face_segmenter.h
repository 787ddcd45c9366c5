// Face and neck segmentation (issue 6, point 3; DESIGN.md data flow): the generic face model,
// placed by the head pose, is projected into the depth image as a sparse mask (each model
// point facing the camera marks a small square, keeping the nearest model depth), densified by
// a morphological closing (dilation then erosion) and a final erosion, and then a pixel is kept
// only where the measured depth agrees with the model's projected depth within a band: a hand
// or an object in front of the face, the background, the shoulders below the neck (outside
// the model) and hair standing off the skin are dropped.
//
// Output: a mask over the level-0 depth image (uint8, 1 = face or neck, 0 = other), with the
// bounding box of the set pixels. All buffers are sized at construction; segment() allocates
// nothing. Deterministic; not thread-safe (one instance per thread).
#pragma once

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
                               // model's outline onto the hair and the shoulders (room scene, with the
                               // scaled model: erode 1 / splat 0.75: precision 0.993, recall 0.928;
                               // erode 1 / splat 0.5: 0.997, 0.912)
  float band_front_m = 0.015f;  // measured depth may be this much nearer than the model ...
  float band_back_m = 0.030f;   // ... or this much farther (the generic model is not the person)
  bool include_neck = true;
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
  SegmentResult segment(std::span<const float> depth_m, const Pose& T_cam_head, float scale = 1.0f) noexcept;

  // Empties the mask (a frame without a pose).
  void clear() noexcept;

  std::span<const std::uint8_t> mask() const noexcept { return mask_; }
  // The densified model depth (metres, 0 = outside the model), for diagnostics.
  std::span<const float> model_depth() const noexcept { return zbuf_; }
  int width() const noexcept { return li_.width; }
  int height() const noexcept { return li_.height; }

 private:
  void clear_box(const recon::PixelBox& b) noexcept;
  void dilate(const recon::PixelBox& b, int r) noexcept;  // mask_ in place (tmp_ as scratch)
  void erode(const recon::PixelBox& b, int r) noexcept;
  void fill_depth(const recon::PixelBox& b, int r) noexcept;

  SegmentParams p_;
  recon::LevelIntrinsics li_;
  std::vector<Vec3f> points_, normals_;
  float spacing_m_;
  std::vector<std::uint8_t> mask_, tmp_;
  std::vector<float> zbuf_, ztmp_;
  recon::PixelBox last_box_;  // the region written by the previous call (cleared first)
};

}  // namespace fm::pose
