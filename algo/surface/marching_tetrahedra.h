// Iso-surface extraction on a regular scalar grid by marching tetrahedra [Doi & Koide 1991].
//
// Why tetrahedra and not cubes: every cube is split into the six Kuhn tetrahedra around its
// main diagonal, which is consistent across neighbouring cubes, and the iso-surface of the
// piecewise-linear interpolant over a simplicial grid is a 2-manifold (no ambiguous cases, no
// cracks, no case table to get wrong). Vertices live on the 7 lattice edge directions of each
// node and are shared through two slab-sized maps, so no vertex is emitted twice. The price is
// about twice as many (less regular) triangles as marching cubes.
//
// Nodes with value == iso count as "above"; edge parameters are clamped to [1e-4, 1 - 1e-4] of
// the edge so that no two vertices coincide and no triangle is degenerate.
#pragma once

#include <cstdint>
#include <vector>

#include "algo/core/types.h"
#include "algo/mesh/tri_mesh.h"

namespace fm {

// Read-only view of node values: value(x, y, z) = values[(z * ny + y) * nx + x], node position
// origin + cell_m * (x, y, z) in metres.
struct ScalarGridView {
  const float* values = nullptr;
  std::int32_t nx = 0, ny = 0, nz = 0;
  Vec3 origin = Vec3::Zero();
  double cell_m = 1.0;
};

class MarchingTetrahedra {
 public:
  // Writes the surface {value = iso} into `out` (cleared first; its capacity is reused). Faces are
  // counter-clockwise seen from the side where value > iso. The surface is open only where it
  // leaves the grid. Allocates only when `out` or the slab maps (7 * nx * ny ints each) must grow.
  // Cost O(#nodes + #output faces). Deterministic. Pre: nx, ny, nz >= 2, values finite.
  void extract(const ScalarGridView& grid, float iso, TriMesh& out);

 private:
  std::vector<std::int32_t> lo_, hi_;  // vertex id per (node of slab z / z+1, edge direction)
};

}  // namespace fm
