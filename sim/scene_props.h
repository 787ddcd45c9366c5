// Simple props for cluttered simulated scenes (issue 6, point 5): a rounded box (a chair back)
// and an ellipsoid (a hand). Closed meshes, faces counter-clockwise seen from outside, metres,
// centred at the origin. Deterministic; allocate (call them at construction, never per frame).
#pragma once

#include "algo/mesh/tri_mesh.h"

namespace fm::sim {

// Axis-aligned box of full size (sx, sy, sz): 8 vertices, 12 faces.
TriMesh make_box(const Vec3& size_m);

// Ellipsoid with semi-axes (rx, ry, rz): a latitude-longitude mesh of `rings` x `segments`.
// Pre: rings >= 3, segments >= 3.
TriMesh make_ellipsoid(const Vec3& semi_axes_m, int rings, int segments);

}  // namespace fm::sim
