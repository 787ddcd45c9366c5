// Uniform bucket grid over a point set, for fixed-radius neighbour counts (sample density).
// Cells are cubes of `cell_m` (metres) over the points' bounding box; points are stored sorted by
// cell (counting sort), so build and queries are deterministic.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "algo/core/types.h"

namespace fm {

class PointGrid {
 public:
  PointGrid() = default;

  // Buckets `points` into cubes of cell_m. Cost O(P + #cells). Allocates only when the point
  // count or the cell count exceeds every earlier build (buffers keep their capacity).
  // The number of cells is capped at max_cells (the cell grows if the box is too large).
  // Pre: cell_m > 0, points finite. An empty input gives an empty grid.
  void build(std::span<const Vec3> points, double cell_m, std::int64_t max_cells = 1 << 22);

  // Number of stored points within radius_m (inclusive) of q. No allocation. Cost O(points in
  // the (2r/cell + 1)^3 cells around q). Pre: built; radius_m > 0.
  std::int32_t count_within(const Vec3& q, double radius_m) const;

  std::size_t size() const noexcept { return sorted_.size(); }

 private:
  std::vector<Vec3> sorted_;               // points ordered by cell
  std::vector<std::int32_t> cell_start_;   // #cells + 1 offsets into sorted_
  std::vector<std::int32_t> cell_of_;      // scratch: cell per input point
  Vec3 origin_ = Vec3::Zero();
  double cell_m_ = 1.0;
  std::int32_t nx_ = 0, ny_ = 0, nz_ = 0;
};

}  // namespace fm
