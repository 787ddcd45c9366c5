// Comparison of a reconstructed surface A with a reference surface B (issue 5, comparison tool):
// rigid ICP of A onto B, then the distances of A's vertices to B in the region around B's nose
// tip, and the share of that region of B that A covers.
#pragma once

#include <cstdint>

#include "algo/core/result.h"
#include "algo/mesh/tri_mesh.h"

namespace fm {

struct CompareParams {
  std::int32_t icp_iterations = 40;
  std::int32_t icp_max_samples = 6000;     // A's vertices used by ICP (evenly strided)
  double icp_initial_distance_m = 0.05;    // pairs farther apart are rejected in the first iteration
  double icp_min_distance_m = 0.002;       // floor of the rejection distance (3 x rms, shrinking)
  double icp_region_factor = 1.2;          // ICP uses A's vertices within factor * radius of the nose tip
  double coverage_distance_m = 0.003;      // a vertex of B is covered if A is this close
};

struct DistanceSummary {
  std::int64_t count = 0;
  double mean = 0.0, sd = 0.0, median = 0.0, p95 = 0.0, max = 0.0;  // metres; sd with n - 1
};

struct SurfaceComparison {
  Eigen::Matrix3d R_ref_a = Eigen::Matrix3d::Identity();  // x_ref = R_ref_a * x_a + t_ref_a
  Vec3 t_ref_a = Vec3::Zero();
  std::int32_t icp_iterations = 0;
  double icp_rms_m = 0.0;                 // point-to-plane rms of the last ICP iteration
  DistanceSummary distance;               // |A vertex - B surface| in the region, after alignment
  double signed_mean_m = 0.0;             // along B's face normal (+ = A outside B)
  double completeness = 0.0;              // area share of B's region within coverage distance of A
};

// a: the surface to assess (any rigid pose near B's: ICP starts from the identity and converges
// from a few centimetres and about 10 degrees). reference: B, metres. reference_nose_tip: in B's
// frame. radius_m: the region = points within radius_m of the nose tip. Distances are unsigned,
// from each vertex of A in the region to B's surface; completeness is area-weighted over B's
// vertices in the region (a third of each incident face). p95 and the median interpolate
// linearly between order statistics (R's quantile type 7).
// Errors: kInvalidArgument (empty mesh, radius <= 0), kNotFound (A has no vertex in the region),
// kNumerical (ICP found fewer than 50 pairs). Allocates (two triangle grids, a copy of A).
// Cost O(F log F + iterations x samples x local triangles + #V(A) + #V(B)). Deterministic.
Result<SurfaceComparison> compare_surfaces(const TriMesh& a, const TriMesh& reference, const Vec3& reference_nose_tip,
                                           double radius_m, const CompareParams& params = {});

}  // namespace fm
