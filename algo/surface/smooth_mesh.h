// Taubin's lambda|mu smoothing [Taubin 1995, "A signal processing approach to fair surface
// design", SIGGRAPH]: alternating umbrella steps x += lambda L(x) and x += mu L(x) (mu < -lambda)
// low-pass filter the surface without the shrinkage of plain Laplacian smoothing.
//
// Why the reconstruction needs it: marching tetrahedra cut each cell into triangles whose
// normals scatter around the true surface normal by tens of degrees (the facets follow the
// tetrahedra, not the surface). Lengths and areas measured on such a mesh come out too large
// (measured over 20 reconstructions of simulated heads: Annuli +2.0 %, Morpho_E +1.0 %, AB +1.1 %
// against the true heads), although every vertex lies within a fraction of a millimetre of the
// true surface. Taubin passes remove that facet noise (a wavelength of a few cells) and keep the
// shape (the pass band): with 12 pairs the biases fall to +0.8 %, +0.6 %, 0.0 % and the mean
// distance to the true head from 0.12-0.21 mm to 0.09-0.20 mm (tools/cmd_landmark_study.cpp,
// facemorph compare); 4 pairs left +1.1 %, +0.7 %, +0.4 %.
#pragma once

#include <cstdint>

#include "algo/mesh/mesh_topology.h"
#include "algo/mesh/tri_mesh.h"

namespace fm {

struct SmoothParams {
  std::int32_t iterations = 12;  // lambda|mu pairs (see above)
  double lambda = 0.5;
  double mu = -0.53;            // pass-band frequency k_PB = 1/lambda + 1/mu ~ 0.11 (Taubin's 0.1)
};

// Smooths `mesh` in place with the uniform (umbrella) Laplacian over its edges; boundary vertices
// stay where they are (the trimmed border is already where the observation ends). Topology is
// unchanged. Deterministic. Allocates the topology and one position buffer. Cost O(iterations x E).
void smooth_taubin(TriMesh& mesh, const SmoothParams& params = {});

// The same with the mesh's topology given (built from these faces, e.g. handed over by
// trim_to_observed): the result is identical, without building the topology again.
void smooth_taubin(TriMesh& mesh, const MeshTopology& topology, const SmoothParams& params = {});

}  // namespace fm
