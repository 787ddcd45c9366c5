// Non-rigid registration of a template point graph to a surface (issue 14, point 2): after the
// statistical fit, the stage the shape model cannot veto. In the manner of optimal-step
// non-rigid ICP [Amberg, Romdhani & Vetter 2007, "Optimal step nonrigid ICP algorithms for
// surface registration", CVPR]: closest-point correspondences, a stiffness term that ties each
// node to its graph neighbours, and a stiffness annealed from stiff to soft, each stage solved
// in closed form and repeated with new correspondences.
//
// Here the unknown per node is a displacement d_i (Amberg's per-vertex affine transforms
// reduce to it when the template is already posed and shaped by the statistical fit, and the
// x, y and z systems decouple: one sparse factorisation per solve serves all three):
//   E(d) = sum_i w_i |x_i + d_i - c_i|^2 + alpha sum_(i,j) in edges |d_i - d_j|^2 + eps |d|^2,
// c_i the closest target point of x_i + d_i, w_i = 1 for a valid pair (closer than
// max_distance_m, normals within max_normal_angle_deg, not on the target's boundary) else 0.
// Nodes without a data term (e.g. landmarks, which need not lie on the surface) follow their
// neighbours through the stiffness.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "algo/core/result.h"
#include "algo/core/types.h"

namespace fm::ssm {

struct Correspondence {
  Vec3 point = Vec3::Zero();
  Vec3 normal = Vec3::Zero();  // unit
};

// Where the template is pulled to: the closest valid point of the target within max_distance_m
// (false when there is none, or it lies on the target's boundary). Implemented by the caller.
class TargetSurface {
 public:
  virtual ~TargetSurface() = default;
  virtual bool closest(const Vec3& x, double max_distance_m, Correspondence& out) const = 0;
};

struct NonrigidParams {
  std::vector<double> stiffness{30.0, 10.0, 3.0, 1.0};  // alpha per stage, stiff to soft
  std::int32_t iterations_per_stage = 2;
  double max_distance_m = 0.008;        // pairs farther apart are not used
  double max_normal_angle_deg = 60.0;   // nor pairs whose normals disagree more
  double inlier_distance_m = 0.002;     // final pairs closer than this count as inliers
  std::int32_t neighbours = 8;          // k of the k-nearest-neighbour graph
};

struct NonrigidResult {
  std::vector<Vec3> nodes;        // displaced nodes (same order as given)
  double rms_m = 0.0;             // over the final valid pairs
  double inlier_share = 0.0;      // data nodes with a final pair within inlier_distance_m
  std::vector<std::uint8_t> inlier;  // per data node
  std::vector<double> distance_m;    // per data node: to its final closest point (inf if none)
  std::int32_t solves = 0;
};

// Symmetric k-nearest-neighbour edges (i < j, sorted, unique) among nodes[0, num_data); each
// node at or after num_data is joined to its k nearest data nodes. Brute force O(N^2).
std::vector<std::array<std::int32_t, 2>> knn_edges(std::span<const Vec3> nodes, std::int32_t num_data, std::int32_t k);

// nodes: N template nodes in the target's frame, the first num_data with unit normals
// (normals.size() == num_data) and a data term. Errors: kInvalidArgument (sizes, params),
// kNumerical (fewer than 30 valid pairs at some step, or the factorisation failed).
// Allocates (the sparse system); cost per solve O(N k) plus the sparse factorisation.
// Deterministic. Thread-safe if target.closest is.
Result<NonrigidResult> nonrigid_icp(std::span<const Vec3> nodes, std::span<const Vec3> normals, std::int32_t num_data,
                                    std::span<const std::array<std::int32_t, 2>> edges, const TargetSurface& target,
                                    const NonrigidParams& params = {});

}  // namespace fm::ssm
