// Closest point on a triangle mesh, for snapping landmarks to the surface.
// Brute force over faces: O(F) per query, no allocation, deterministic (lowest face id wins ties).
#pragma once

#include "algo/mesh/tri_mesh.h"

namespace fm {

struct ClosestPoint {
  SurfacePoint where;
  Vec3 position = Vec3::Zero();
  double distance = 0.0;  // metres
};

// Closest point on triangle (a, b, c) to p, with its barycentric weights [Ericson 2005, 5.1.5].
Vec3 closest_point_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c, Vec3* bary);

// Pre: mesh has at least one face.
ClosestPoint closest_point_on_mesh(const TriMesh& mesh, const Vec3& p);

}  // namespace fm
