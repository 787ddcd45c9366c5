// One dense TSDF volume of fixed size (KinectFusion), allocated once. Axis-aligned in the
// world frame (recon_types.h); voxel (i, j, k) has its centre at origin + (i+.5, j+.5, k+.5) *
// voxel_size. Memory: 4 bytes a voxel (16 MB for the default 160^3).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "algo/recon/recon_types.h"
#include "algo/recon/tsdf_kernel.h"

namespace fm::recon {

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

  // Projects every voxel centre into depth_m (level-0 depth, metres, 0 = invalid, li its
  // intrinsics, nearest pixel) seen from T_world_cam and updates it with update_voxel().
  // Returns the number of voxels updated. Cost O(resolution^3). Allocates nothing.
  // Pre: depth_m.size() == li.width * li.height.
  int integrate(std::span<const float> depth_m, const LevelIntrinsics& li, const Pose& T_world_cam) noexcept;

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
  const VolumeConfig& config() const noexcept { return cfg_; }
  int resolution() const noexcept { return cfg_.resolution; }
  float voxel_size_m() const noexcept { return voxel_size_; }
  float truncation_m() const noexcept { return cfg_.truncation_m; }
  float side_m() const noexcept { return voxel_size_ * static_cast<float>(cfg_.resolution); }
  const Vec3f& origin() const noexcept { return origin_; }  // min corner, world frame
  Vec3f centre() const noexcept { return origin_ + Vec3f::Constant(0.5f * side_m()); }
  std::size_t memory_bytes() const noexcept { return voxels_.size() * sizeof(Voxel); }

 private:
  std::size_t index(int i, int j, int k) const noexcept {
    const auto n = static_cast<std::size_t>(cfg_.resolution);
    return (static_cast<std::size_t>(k) * n + static_cast<std::size_t>(j)) * n + static_cast<std::size_t>(i);
  }
  void integrate_row(int j, int k, std::span<const float> depth_m, const LevelIntrinsics& li,
                     const Pose& T_cam_world, int& updated) noexcept;

  VolumeConfig cfg_;
  float voxel_size_;
  Vec3f origin_ = Vec3f::Zero();
  std::vector<Voxel> voxels_;
};

}  // namespace fm::recon
