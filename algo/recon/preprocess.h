// Depth preprocessing (KinectFusion, Newcombe et al. 2011, section 3.2): raw Kinect v1
// disparity -> metres, invalid and flying pixels removed, bilateral filter, three-level
// pyramid, vertex and normal maps per level (camera frame).
//
// Use per frame, in this order: load_raw(raw); [mask pixels, e.g. mask_outside_sphere()];
// build_levels(). Or, when only a sphere of the scene matters (the head), the cheaper order
// convert_raw(raw); [find the sphere on converted_m()]; keep_sphere(); build_levels(), which
// tests for flying pixels only inside the sphere's image box and gives the same depth_m() as
// load_raw + mask_outside_sphere. All buffers are sized from the Intrinsics at construction; the per-frame
// calls allocate nothing. Deterministic; not thread-safe (one FramePyramid per thread).
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "algo/core/camera.h"
#include "algo/recon/recon_types.h"

namespace fm::recon {

struct PreprocessParams {
  // How the sensor's samples read (Kinect disparity or millimetres): one table maps every
  // possible uint16 sample to metres, so the per-pixel conversion is the same lookup for both.
  DepthEncoding encoding = DepthEncoding::kKinectDisparity11;
  float min_depth_m = 0.4f;   // Kinect v1 near limit; closer or farther -> invalid
  float max_depth_m = 2.0f;
  // Flying pixels: a pixel whose depth differs from a valid 8-neighbour by more than
  // flying_jump_rel * z (2.4 cm at 0.8 m) is removed. A real surface at 80 deg to the view ray
  // changes by about 8 mm per pixel at 0.8 m, so only silhouettes trip this; it also erodes
  // true depth edges by one pixel, which are unreliable on a Kinect anyway.
  float flying_jump_rel = 0.03f;
  // Bilateral filter, exact 7x7 window (KinectFusion values): spatial sigma in pixels, range
  // sigma in metres. The range weight comes from a 256-entry table over [0, 3 sigma]
  // (larger depth differences get weight 0), so no exp() runs per pixel. Only valid pixels are
  // filtered and only valid neighbours contribute, so masking the frame first (head ROI) makes
  // the filter cost proportional to the kept pixels.
  float bilateral_sigma_px = 4.0f;
  float bilateral_sigma_m = 0.04f;
  // Pyramid: 2x2 block average of the valid pixels within this depth of the block's first valid
  // pixel (row-major order) -- averaging across an edge would create points in mid-air.
  float pyramid_consistency_m = 0.02f;
  // Normals: a pixel gets a normal only if its four neighbours are valid and within
  // normal_jump_rel * z * 2^level of it.
  float normal_jump_rel = 0.03f;
};

class FramePyramid {
 public:
  static constexpr int kRadius = 3;  // 7x7 bilateral window

  // Every allocation happens here. Pre: intr.width and intr.height divisible by 4.
  FramePyramid(const Intrinsics& intr, const PreprocessParams& params);

  // raw: width*height samples in params().encoding (11-bit disparities, kKinectNoData = none;
  // or millimetres, 0 = none). Fills depth_m() (metres, 0 = invalid) with range-checked,
  // flying-pixel-free depth. Pre: raw.size() == width*height.
  void load_raw(std::span<const std::uint16_t> raw) noexcept;
  // raw -> converted_m() only (metres, range-checked, flying pixels still in); depth_m() is
  // left as it was until keep_sphere(). Pre: raw.size() == width*height.
  void convert_raw(std::span<const std::uint16_t> raw) noexcept;
  // After convert_raw(): depth_m() = converted_m() without its flying pixels, over the whole
  // frame (load_raw() is convert_raw() and this). Returns the number of pixels kept.
  int drop_flying_pixels() noexcept;
  // After convert_raw(): depth_m() = the flying-pixel-free converted depth inside the sphere,
  // 0 elsewhere (exactly load_raw + mask_outside_sphere). Returns the number of pixels kept.
  int keep_sphere(const Vec3f& centre_cam, float radius_m) noexcept;
  // After load_raw() or keep_sphere(): sets to 0 every pixel of depth_m() whose mask value is 0
  // (mask: width*height, level 0, e.g. a face segmentation). Returns the pixels kept.
  // Pre: mask.size() == width*height.
  int keep_mask(std::span<const std::uint8_t> mask) noexcept;
  // Sets to 0 every pixel of depth_m() whose 3-D point (camera frame) is farther than radius_m
  // from centre_cam. Returns the number of pixels kept.
  int mask_outside_sphere(const Vec3f& centre_cam, float radius_m) noexcept;
  // Bilateral filter of depth_m() into level 0, block-average pyramid, vertex and normal maps.
  void build_levels() noexcept;
  // After build_levels(): invalidates the map points (all levels) lower in the image than
  // y_max_cam (camera y points down), so that tracking ignores them while depth_m() still
  // holds them for fusion. Returns the level-0 points with a normal that remain.
  int drop_points_below(float y_max_cam) noexcept;
  // After build_levels(): invalidates the map points (all levels) whose level-0 pixel (a
  // coarser pixel's centre) has mask value `value`: fused, not tracked. Returns as above.
  int drop_points_masked(std::span<const std::uint8_t> mask, std::uint8_t value) noexcept;

  // Level-0 depth after load_raw (and masking), unfiltered: the input of TSDF integration
  // (KinectFusion fuses the raw depth, the filtered one is for tracking). Writers may only
  // invalidate pixels (set 0): the pyramid tracks the bounding box of the valid ones.
  std::span<const float> depth_m() const noexcept { return depth_; }
  std::span<float> depth_m() noexcept { return depth_; }
  // After convert_raw() or load_raw(): the depth before flying-pixel removal and masking.
  std::span<const float> converted_m() const noexcept { return converted_; }
  std::span<const float> filtered_m(int level) const noexcept { return filtered_[static_cast<std::size_t>(level)]; }
  const PointNormalMap& map(int level) const noexcept { return maps_[static_cast<std::size_t>(level)]; }
  const LevelIntrinsics& intrinsics(int level) const noexcept { return intr_[static_cast<std::size_t>(level)]; }
  const PreprocessParams& params() const noexcept { return p_; }
  // Valid vertices with a normal on level 0 after build_levels().
  int valid_points() const noexcept { return valid_points_; }
  // After build_levels(): the pixels of `level` outside this box are invalid (0 in filtered_m,
  // invalid in map) -- the bounding box of the valid depth, so that later stages can skip the rest.
  const PixelBox& valid_box(int level) const noexcept { return box_[static_cast<std::size_t>(level)]; }

 private:
  // Writes depth_ inside box from converted_ (flying pixels dropped; inside the sphere if
  // radius_m > 0), clears the rest of the previous depth box, sets depth_box_. Returns kept.
  int remove_flying_pixels(PixelBox box, const Vec3f& centre_cam, float radius_m) noexcept;
  void bilateral() noexcept;
  void downsample(int level) noexcept;
  void compute_maps(int level) noexcept;
  // drop_points_below / drop_points_masked: invalidates the map points (all levels, inside each
  // level's box) for which drop(level, u, v, vertex) holds; recounts the level-0 points with a
  // normal. Defined in preprocess.cpp (only instantiated there).
  template <typename Drop>
  int drop_points_where(Drop drop) noexcept;

  PreprocessParams p_;
  std::array<LevelIntrinsics, kPyramidLevels> intr_;
  std::vector<float> converted_;  // metres, before flying-pixel removal
  std::vector<float> depth_;      // metres, level 0, unfiltered
  std::array<std::vector<float>, kPyramidLevels> filtered_;
  std::array<PointNormalMap, kPyramidLevels> maps_;
  // Sample value -> depth, range-checked (0 = invalid): 2048 entries for disparity (larger
  // values clamp to the no-data entry), 65536 for millimetres. Sized once.
  std::vector<float> metres_;
  std::array<float, 7 * 7> spatial_w_{};
  std::array<float, 256> range_w_{};
  float range_bin_inv_ = 0;
  int valid_points_ = 0;
  std::array<PixelBox, kPyramidLevels> box_;  // per level: outside it, filtered_ and maps_ are invalid
  PixelBox depth_box_;                        // outside it, depth_ is 0
  // remove_flying_pixels(): the 3-wide horizontal max and min (of the valid samples) of three
  // rows, a ring indexed by row % 3, width floats each. Sized once.
  std::array<std::vector<float>, 3> row_max_, row_min_;
};

}  // namespace fm::recon
