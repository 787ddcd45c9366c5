// Trimming a closed Poisson surface to the region the sensor observed (the face and neck),
// as the paper needs it: a manifold mesh with exactly one boundary loop, no holes, no duplicates,
// one connected component. Poisson closes the surface everywhere (the back of the head that was
// never seen); those parts have no samples nearby and are cut away.
//
// Method: per output vertex the sample density = #input points within density_radius_m / (pi r^2),
// smoothed over the mesh neighbours; a face is observed when the mean density of its corners is at
// least min_density_ratio x the median density at the samples themselves. Only the connected
// Poisson surface with the most observed area is kept (stray samples can close small bubbles of
// their own). Clean-up, repeated until
// nothing changes: keep the largest observed component (islands go), re-add every unobserved
// region except the largest one (inner holes are filled with the Poisson surface itself, which is
// the best available guess there), and split pinched vertices (two fans) by dropping all fans but
// the largest. On a genus-0 surface this leaves exactly one boundary loop. Poisson's surface can
// have small handles, though (where the samples thin out); when the region left is not a disk
// (V - E + F != 1: a handle kept, or a second boundary loop at the mouth of a handle whose other
// end is unobserved), it is grown again from its densest face as a disk, a face at a time, densest
// first, each kept face joining only when the region stays a disk: seams of faces are left out
// where the fronts meet around a handle. A region that is a disk already is not touched.
#pragma once

#include <cstdint>
#include <optional>
#include <span>

#include "algo/core/result.h"
#include "algo/mesh/mesh_topology.h"
#include "algo/mesh/tri_mesh.h"

namespace fm {

struct TrimParams {
  double density_radius_m = 0.005;   // neighbour-count radius (a few sample spacings, >= 1 grid cell)
  double min_density_ratio = 0.3;    // observed: density >= ratio * median sample density
  std::int32_t smoothing_iterations = 2;  // neighbour averaging of the vertex density
  std::int32_t max_cleanup_rounds = 16;
};

// `closed`: the Poisson output (manifold, consistently oriented; closed or open at the grid
// boundary). `points`: the samples that produced it (same frame, metres). Returns the trimmed mesh
// (vertices renumbered in ascending original order, faces in ascending original order).
// Errors: kInvalidArgument (empty input, bad params), kNotFound (no observed face),
// kNumerical (the clean-up did not converge or the result is not a clean face mesh; the message
// carries the check_mesh summary). Allocates (topology, density, output). Cost O((V + F) log F +
// V * neighbours within the radius). Deterministic. Thread-safe (no shared state).
Result<TriMesh> trim_to_observed(const TriMesh& closed, std::span<const Vec3> points, const TrimParams& params);

// The same, and on success also hands over the trimmed mesh's topology, which the trim builds
// for its own checks anyway (on error `topology` is reset). It stays valid while the mesh's faces
// do not change (moving vertices, as smooth_taubin does, keeps it valid), so a caller that
// smooths, checks and measures the mesh need not build it again: in the daemon, where every
// large buffer is mapped fresh, each build of a face's topology costs about 3,400 page faults.
Result<TriMesh> trim_to_observed(const TriMesh& closed, std::span<const Vec3> points, const TrimParams& params,
                                 std::optional<MeshTopology>& topology);

}  // namespace fm
