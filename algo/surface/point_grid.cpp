#include "algo/surface/point_grid.h"

#include <algorithm>
#include <cmath>

#include "algo/core/assert.h"

namespace fm {
namespace {

std::int32_t clamp_cell(double x, std::int32_t n) {
  const auto c = static_cast<std::int32_t>(std::floor(x));
  return std::clamp(c, 0, n - 1);
}

}  // namespace

void PointGrid::build(std::span<const Vec3> points, double cell_m, std::int64_t max_cells) {
  FM_ASSERT(cell_m > 0.0, "PointGrid: cell size must be positive");
  sorted_.clear();
  if (points.empty()) {
    nx_ = ny_ = nz_ = 0;
    return;
  }
  Vec3 lo = points[0], hi = points[0];
  for (const Vec3& p : points) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  const Vec3 extent = hi - lo;
  double cell = cell_m;
  for (;;) {
    const Vec3 n = (extent / cell).array().floor() + 1.0;
    if (n.prod() <= static_cast<double>(max_cells)) break;
    cell *= 1.25;
  }
  origin_ = lo;
  cell_m_ = cell;
  nx_ = static_cast<std::int32_t>(std::floor(extent.x() / cell)) + 1;
  ny_ = static_cast<std::int32_t>(std::floor(extent.y() / cell)) + 1;
  nz_ = static_cast<std::int32_t>(std::floor(extent.z() / cell)) + 1;
  const std::size_t cells = ix(nx_) * ix(ny_) * ix(nz_);
  cell_start_.assign(cells + 1, 0);
  cell_of_.resize(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Vec3 g = (points[i] - origin_) / cell_m_;
    const std::int32_t c = (clamp_cell(g.z(), nz_) * ny_ + clamp_cell(g.y(), ny_)) * nx_ + clamp_cell(g.x(), nx_);
    cell_of_[i] = c;
    ++cell_start_[ix(c) + 1];
  }
  for (std::size_t c = 0; c < cells; ++c) cell_start_[c + 1] += cell_start_[c];
  sorted_.resize(points.size());
  // Scatter in input order (stable), advancing each cell's offset as its cursor.
  for (std::size_t i = 0; i < points.size(); ++i) {
    const std::size_t c = ix(cell_of_[i]);
    sorted_[ix(cell_start_[c])] = points[i];
    ++cell_start_[c];
  }
  // Offsets were advanced to the ends; shift back to the starts.
  for (std::size_t c = cells; c > 0; --c) cell_start_[c] = cell_start_[c - 1];
  cell_start_[0] = 0;
}

std::int32_t PointGrid::count_within(const Vec3& q, double radius_m) const {
  if (sorted_.empty()) return 0;
  const Vec3 glo = (q - origin_).array() / cell_m_ - radius_m / cell_m_;
  const Vec3 ghi = (q - origin_).array() / cell_m_ + radius_m / cell_m_;
  if (ghi.x() < 0 || ghi.y() < 0 || ghi.z() < 0 || glo.x() >= nx_ || glo.y() >= ny_ || glo.z() >= nz_) return 0;
  const std::int32_t x0 = clamp_cell(glo.x(), nx_), x1 = clamp_cell(ghi.x(), nx_);
  const std::int32_t y0 = clamp_cell(glo.y(), ny_), y1 = clamp_cell(ghi.y(), ny_);
  const std::int32_t z0 = clamp_cell(glo.z(), nz_), z1 = clamp_cell(ghi.z(), nz_);
  const double r2 = radius_m * radius_m;
  std::int32_t count = 0;
  for (std::int32_t z = z0; z <= z1; ++z) {
    for (std::int32_t y = y0; y <= y1; ++y) {
      const std::size_t row = (ix(z) * ix(ny_) + ix(y)) * ix(nx_);
      const std::size_t b = ix(cell_start_[row + ix(x0)]), e = ix(cell_start_[row + ix(x1) + 1]);
      for (std::size_t i = b; i < e; ++i) count += (sorted_[i] - q).squaredNorm() <= r2 ? 1 : 0;
    }
  }
  return count;
}

}  // namespace fm
