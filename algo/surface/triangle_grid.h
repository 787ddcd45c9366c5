// Uniform grid over the triangles of a mesh for fast closest-point queries (the brute-force
// closest_point_on_mesh is O(F) per query). Each triangle is listed in every cell its bounding
// box touches; a query scans shells of cells around the query until no unscanned cell can hold a
// closer point.
#pragma once

#include <cstdint>
#include <vector>

#include "algo/mesh/closest_point.h"
#include "algo/mesh/tri_mesh.h"

namespace fm {

class TriangleGrid {
 public:
  // Borrows `mesh` (it must outlive the grid and not change). cell_m <= 0 picks 2 x the mean edge
  // length (capped so that the grid has at most ~4M cells). Allocates; cost O(F + #cells).
  // Pre: mesh has at least one face, indices valid.
  explicit TriangleGrid(const TriMesh& mesh, double cell_m = 0.0);

  // Closest point on the mesh to q if one lies within max_distance_m (metres); false otherwise.
  // No allocation, const, thread-safe. Deterministic (first-found wins ties in a fixed order).
  // Cost: about the triangles within max(distance, cell) of q.
  bool closest_point(const Vec3& q, double max_distance_m, ClosestPoint& out) const;

 private:
  void scan_cell(std::int32_t cx, std::int32_t cy, std::int32_t cz, const Vec3& q, ClosestPoint& best) const;

  const TriMesh* mesh_;
  Vec3 origin_ = Vec3::Zero();
  double cell_m_ = 1.0;
  std::int32_t nx_ = 1, ny_ = 1, nz_ = 1;
  std::vector<std::int32_t> start_;  // #cells + 1
  std::vector<FaceId> faces_;
};

}  // namespace fm
