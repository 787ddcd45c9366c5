// Oriented points on the TSDF's zero level set: the input of Poisson surface reconstruction
// (algo/surface, Kazhdan et al. 2006).
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Geometry>

#include "algo/core/types.h"
#include "algo/recon/tsdf_volume.h"

namespace fm::recon {

struct SurfacePointParams {
  std::uint16_t min_weight = 4;  // both voxels of an edge seen at least this often
};

// For every pair of voxels adjacent along x, y or z whose TSDF changes sign, both with
// weight >= min_weight and not both saturated at +-1 (a jump between two truncated values is
// a silhouette artefact, not a surface), emits the linearly interpolated crossing and the
// normalised trilinear TSDF gradient there (pointing out of the surface), both mapped by
// T_out_world (metres). Points come in voxel index order (k, j, i, then axis x, y, z), so the
// output is deterministic. Clears and refills points and normals (their capacity is reused).
// Cost O(resolution^3).
void extract_surface_points(const TsdfVolume& volume, const SurfacePointParams& p, const Eigen::Isometry3d& T_out_world,
                            std::vector<Vec3>& points, std::vector<Vec3>& normals);

}  // namespace fm::recon
