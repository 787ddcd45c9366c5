// Raycasting the TSDF (KinectFusion section 3.5): the model's predicted vertex and normal maps
// seen from a pose, the reference of the next frame's ICP.
#pragma once

#include <array>
#include <cstdint>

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
};

// The model's maps on kPyramidLevels levels, WORLD frame. Level 0 is raycast, level l > 0
// subsamples pixel (2u, 2v) of level l-1 (intrinsics level_intrinsics(intr, l, false)).
// Sized at construction; raycast() rewrites it in place.
struct ModelPyramid {
  explicit ModelPyramid(const Intrinsics& intr);

  std::array<PointNormalMap, kPyramidLevels> maps;
  std::array<LevelIntrinsics, kPyramidLevels> intr;
  Pose T_world_cam = Pose::Identity();  // pose the maps were cast from
  int hits = 0;                         // valid level-0 pixels
};

// Casts one ray per level-0 pixel from T_world_cam through the volume; a hit is the first
// positive-to-negative zero crossing (linear refinement between the two samples), its normal
// the normalised TSDF gradient (pointing out of the surface, towards the camera). Rays that
// meet a negative-to-positive crossing (a back face) stop without a hit. Allocates nothing;
// deterministic. Cost O(pixels hitting the cube x cube depth / step).
void raycast(const TsdfVolume& volume, const Pose& T_world_cam, const RaycastParams& p, ModelPyramid& out) noexcept;

}  // namespace fm::recon
