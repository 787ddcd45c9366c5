// One dense TSDF volume of fixed size (KinectFusion), allocated once. Axis-aligned in the
// world frame (recon_types.h); voxel (i, j, k) has its centre at origin + (i+.5, j+.5, k+.5) *
// voxel_size. Memory: 4 bytes a voxel (16 MB for the default 160^3; a resolution that is not a
// multiple of the block size is padded to one) plus one byte per block.
//
// Blocks: the voxels are grouped in cubes of kBlockVoxels^3. Integration visits only the blocks
// whose depth range can meet the truncation band of the frame (DepthTiles bounds the frame's
// depth over the block's image footprint); each block remembers whether it holds a voxel near a
// surface (seen and not saturated), so that raycasting can leap over the empty ones.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "algo/recon/recon_types.h"
#include "algo/recon/tsdf_kernel.h"

namespace fm::recon {

// Minimum and maximum valid depth over square tiles of a depth map: a conservative bound of the
// depth over any image rectangle, for culling the volume's blocks. Sized once; build() per frame.
class DepthTiles {
 public:
  static constexpr int kTilePixels = 8;

  // Every allocation happens here. Pre: width, height > 0.
  DepthTiles(int width, int height);

  // Rebuilds the bounds from depth_m (width*height, metres, 0 = invalid). Allocates nothing.
  void build(std::span<const float> depth_m) noexcept;
  // Bounds of the valid depth over the pixels [u0, u1] x [v0, v1] (inclusive, clamped to the
  // image, rounded out to whole tiles); false if none is valid there.
  bool bounds(int u0, int v0, int u1, int v1, float& d_min, float& d_max) const noexcept;

  // Bounds of the valid depth over tile (tx, ty) and its 8 neighbours (after build()); false if
  // none of them holds a valid pixel.
  bool neighbourhood_bounds(int tx, int ty, float& d_min, float& d_max) const noexcept {
    const std::size_t t = static_cast<std::size_t>(ty) * static_cast<std::size_t>(tiles_x_) + static_cast<std::size_t>(tx);
    d_min = near_min_[t];
    d_max = near_max_[t];
    return d_max > 0.0f;
  }
  int width() const noexcept { return width_; }
  int height() const noexcept { return height_; }

 private:
  int width_, height_, tiles_x_, tiles_y_;
  std::vector<float> min_, max_;            // per tile; min_ = +inf, max_ = 0 where no pixel is valid
  std::vector<float> near_min_, near_max_;  // the same over each tile's 3 x 3 neighbourhood
};

struct VolumeConfig {
  int resolution = 160;          // voxels a side: 160 x 2 mm = 0.32 m, a head and upper neck
  float voxel_size_m = 0.002f;
  // Truncation 8 mm = 4 voxels: about 5 sigma of the Kinect v1 depth noise at 0.8 m (1.6 mm with
  // quantisation, DESIGN.md), so one frame's surface lies inside the band, while staying below
  // the half-thickness scale of the nose so the two sides of thin parts barely interfere.
  float truncation_m = 0.008f;
  std::uint16_t max_weight = 64;
};

class TsdfVolume {
 public:
  // Every allocation happens here. Pre: resolution >= 2, voxel_size_m > 0, truncation_m > 0.
  explicit TsdfVolume(const VolumeConfig& cfg);

  // Clears every voxel to "unseen", in place. The placement is kept.
  void reset() noexcept;
  // Centres the cube on centre_world (metres).
  void place(const Vec3f& centre_world) noexcept;

  static constexpr int kBlockVoxels = 8;  // a power of two (index())

  // Projects the voxel centres into depth_m (level-0 depth, metres, 0 = invalid, li its
  // intrinsics, nearest pixel) seen from T_world_cam and updates them with update_voxel().
  // Only blocks that can hold a voxel within the truncation band are visited (tiles, rebuilt
  // here from depth_m, bound the depth); in them every voxel at most the truncation behind the
  // measured surface is updated, free space in front included. Blocks entirely farther than the
  // truncation in front of the surface are not carved: the band is what the surface needs.
  // Returns the number of voxels updated. Cost O(blocks + band voxels). Allocates nothing.
  // Pre: depth_m.size() == li.width * li.height == tiles' size.
  int integrate(std::span<const float> depth_m, const LevelIntrinsics& li, const Pose& T_world_cam,
                DepthTiles& tiles) noexcept;

  // Trilinear TSDF (units of truncation) at p_world; false if p is outside the voxel-centre
  // lattice or any of the 8 voxels has weight < min_weight.
  bool sample(const Vec3f& p_world, float& tsdf, std::uint16_t min_weight = 1) const noexcept;
  // The voxel whose centre is nearest to p_world, or nullptr outside the cube (a cheap probe).
  const Voxel* nearest(const Vec3f& p_world) const noexcept;
  // Central-difference TSDF gradient at p_world (one voxel apart), unnormalised, world frame;
  // false where a sample is missing.
  bool gradient(const Vec3f& p_world, Vec3f& grad) const noexcept;

  const Voxel& voxel(int i, int j, int k) const noexcept { return voxels_[index(i, j, k)]; }
  Voxel& voxel(int i, int j, int k) noexcept { return voxels_[index(i, j, k)]; }
  Vec3f voxel_centre(int i, int j, int k) const noexcept {
    return origin_ + voxel_size_ * Vec3f(static_cast<float>(i) + 0.5f, static_cast<float>(j) + 0.5f,
                                         static_cast<float>(k) + 0.5f);
  }
  // Blocks a side, and whether block (bi, bj, bk) holds a seen voxel whose TSDF is below +1
  // (sticky until reset(): a conservative "a surface may be here").
  int blocks_per_side() const noexcept { return blocks_; }
  bool block_near_surface(int bi, int bj, int bk) const noexcept {
    return block_flags_[(static_cast<std::size_t>(bk) * static_cast<std::size_t>(blocks_) + static_cast<std::size_t>(bj)) *
                            static_cast<std::size_t>(blocks_) +
                        static_cast<std::size_t>(bi)] != 0;
  }
  int blocks_near_surface() const noexcept;
  // Blocks the last integrate() visited (the rest were culled).
  int blocks_visited() const noexcept { return blocks_visited_; }
  const VolumeConfig& config() const noexcept { return cfg_; }
  int resolution() const noexcept { return cfg_.resolution; }
  float voxel_size_m() const noexcept { return voxel_size_; }
  float truncation_m() const noexcept { return cfg_.truncation_m; }
  float side_m() const noexcept { return voxel_size_ * static_cast<float>(cfg_.resolution); }
  const Vec3f& origin() const noexcept { return origin_; }  // min corner, world frame
  Vec3f centre() const noexcept { return origin_ + Vec3f::Constant(0.5f * side_m()); }
  std::size_t memory_bytes() const noexcept { return voxels_.size() * sizeof(Voxel) + block_flags_.size(); }

 private:
  // Bricked layout: the voxels of each block are contiguous (2 KB, x fastest inside), blocks in
  // x, y, z order, so that integrating a block or marching a ray through it stays in a few
  // cache lines instead of touching a row of the whole volume per voxel row.
  std::size_t index(int i, int j, int k) const noexcept {
    constexpr int s = 3, m = kBlockVoxels - 1;  // kBlockVoxels == 1 << s
    const auto nb = static_cast<std::size_t>(blocks_);
    const std::size_t block = (static_cast<std::size_t>(k >> s) * nb + static_cast<std::size_t>(j >> s)) * nb +
                              static_cast<std::size_t>(i >> s);
    return block * (kBlockVoxels * kBlockVoxels * kBlockVoxels) +
           static_cast<std::size_t>((((k & m) << s) + (j & m)) << s) + static_cast<std::size_t>(i & m);
  }
  // The 8 TSDF values of the cell holding p_world (x fastest) and p's position in it.
  bool cell(const Vec3f& p_world, std::uint16_t min_weight, std::array<float, 8>& c, Vec3f& frac) const noexcept;
  // Updates voxels i0..i1-1 of row (j, k); returns whether one of them is now near a surface.
  bool integrate_row(int i0, int i1, int j, int k, std::span<const float> depth_m, const LevelIntrinsics& li,
                     const Pose& T_cam_world, int& updated) noexcept;
  // Whether the voxels [i0, i0 + size) x [j0, ...) x [k0, ...) can hold one of the band.
  bool box_in_band(int i0, int j0, int k0, int size, const LevelIntrinsics& li, const Pose& T_cam_world,
                   const DepthTiles& tiles) const noexcept;

  VolumeConfig cfg_;
  float voxel_size_;
  int blocks_;  // ceil(resolution / kBlockVoxels)
  int blocks_visited_ = 0;
  Vec3f origin_ = Vec3f::Zero();
  std::vector<Voxel> voxels_;
  std::vector<std::uint8_t> block_flags_;
};

}  // namespace fm::recon
