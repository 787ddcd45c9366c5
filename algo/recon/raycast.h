// Raycasting the TSDF (KinectFusion section 3.5): the model's predicted vertex and normal maps
// seen from a pose, the reference of the next frame's ICP.
#pragma once

#include <array>
#include <cstdint>
#include <span>

#include "algo/core/camera.h"
#include "algo/recon/recon_types.h"
#include "algo/recon/tsdf_volume.h"

namespace fm::recon {

struct RaycastParams {
  // March step: step_factor * truncation while the TSDF is unknown or saturated, the distance
  // the TSDF promises (times step_factor, at least one voxel) inside the band. Below 1 so the
  // band (2 x truncation wide) is never jumped over.
  float step_factor = 0.8f;
  std::uint16_t min_weight = 1;  // all 8 trilinear corners need at least this weight
  // The finest model level the reconstructor raycasts (ModelPyramid::first_level): 1 = half
  // resolution, a quarter of the rays; ICP's finest level then associates its full-resolution
  // points with the half-resolution model, whose points and normals lie on the same surface.
  int level = 1;
};

// The model's maps on kPyramidLevels levels, WORLD frame. Level `first_level` is raycast, level
// l > first_level subsamples pixel (2u, 2v) of level l-1 (intrinsics level_intrinsics(intr, l,
// false)); levels below first_level are empty (ICP then associates its finer frame levels with
// the first model level). Sized at construction; raycast() rewrites it in place.
struct ModelPyramid {
  // Pre: 0 <= first_level < kPyramidLevels.
  explicit ModelPyramid(const Intrinsics& intr, int first_level = 0);

  std::array<PointNormalMap, kPyramidLevels> maps;
  std::array<LevelIntrinsics, kPyramidLevels> intr;
  int first_level = 0;
  Pose T_world_cam = Pose::Identity();  // pose the maps were cast from
  PixelBox cast_box;                    // pixels of first_level rewritten by the last cast (outside: invalid)
  int hits = 0;                         // valid first-level pixels
};

// Optional guide of a raycast from the pose a frame was just fused from: that frame's level-0
// depth (metres, 0 = invalid) and its tiles (DepthTiles, built by the integration).
struct RaycastGuide {
  std::span<const float> depth_m;
  const DepthTiles* tiles = nullptr;
};

// Casts one ray per first-level pixel from T_world_cam through the volume; a hit is the first
// positive-to-negative zero crossing (linear refinement between the two samples), its normal
// the normalised TSDF gradient (pointing out of the surface, towards the camera). Rays that
// meet a negative-to-positive crossing (a back face) stop without a hit. Rays leap over blocks
// without a voxel near a surface.
// With a guide (the frame fused from this very pose), only the pixels of tiles holding depth and
// their 8 neighbour tiles are cast (the head moves a few pixels a frame; the rest of the map is
// left invalid), and a ray marches only within 1.5 truncations of the depth its pixel saw (of
// the depth range of its tile neighbourhood where it saw none): the surface just fused lies in
// the band around that depth; a model surface farther from it is not returned. Allocates nothing;
// deterministic. Cost O(cast pixels x steps), steps ~ cube depth / step without a guide.
void raycast(const TsdfVolume& volume, const Pose& T_world_cam, const RaycastParams& p, ModelPyramid& out,
             const RaycastGuide& guide = {}) noexcept;

}  // namespace fm::recon
