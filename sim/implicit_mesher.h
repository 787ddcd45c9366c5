// Meshing an implicit surface on a sparse lattice (the foreign heads of sim/foreign_head.h):
// marching tetrahedra over the cubes of a regular lattice, only in the blocks of cubes the
// surface can reach, then every vertex moved onto the exact zero set and relaxed along it.
//
// Why not the head generator's meridians: the foreign family must not share our generator's
// topology or parametrisation. A lattice mesh has none of its own: its connectivity comes from
// where the surface crosses the lattice, so two heads (or one head at two cell sizes) share no
// vertex order, the triangles are irregular and isotropic, and the density is a free parameter.
//
// Method: the lattice (optionally mapped, see lattice_to_space) is split into blocks of kBlockCells^3 cubes; a block is visited only when
// |f| at its (mapped) centre is below `band_factor` times its radius in space (f must be a
// distance-like field: |grad f| about 1 near the surface, never above band_factor). Each cube is split into the six
// Kuhn tetrahedra around its main diagonal (consistent between neighbours, so the
// piecewise-linear iso-surface is a closed 2-manifold), vertices live on lattice edges and are
// shared through a map keyed by the edge. Triangles face the side where f > 0. Then the largest
// connected component is kept, every vertex takes `project_iterations` Newton steps onto f = 0
// (numerical gradient, each step at most half a cell), and `relax_iterations` rounds move each
// vertex halfway to its neighbours' centroid within its tangent plane and project it again.
#pragma once

#include <cstdint>
#include <functional>

#include "algo/core/types.h"
#include "algo/mesh/tri_mesh.h"

namespace fm::sim {

struct ImplicitMeshParams {
  Vec3 box_min = Vec3::Zero();     // the lattice covers [box_min, box_max] (metres)
  Vec3 box_max = Vec3::Zero();
  double cell_m = 0.0015;          // lattice spacing: the mesh's edge length is about this
  double band_factor = 2.0;        // block visited when |f(centre)| < band_factor x its radius
  std::int32_t project_iterations = 4;
  std::int32_t relax_iterations = 3;
  // Vertices with keep_still(p) true are neither projected nor relaxed (e.g. on a cut plane).
  std::function<bool(const Vec3&)> keep_still;
  // Optional: the lattice lives in a space u and the surface is meshed at p = lattice_to_space(u)
  // (smooth and one to one): a map that is the identity near what matters and stretches away
  // from it gives a mesh fine there and coarser elsewhere.
  std::function<Vec3(const Vec3&)> lattice_to_space;
};

// The surface {f = 0} of a field negative inside, faces counter-clockwise seen from outside
// (f > 0). Closed where the surface stays inside the box. Deterministic (the same field and
// parameters give the same bytes); allocates; cost O(visited blocks x kBlockCells^3 evaluations +
// vertices x (project + relax) x 7 evaluations). Pre: cell_m > 0, box_max > box_min (FM_ASSERT).
TriMesh mesh_implicit(const std::function<double(const Vec3&)>& f, const ImplicitMeshParams& params);

inline constexpr std::int32_t kBlockCells = 8;

}  // namespace fm::sim
