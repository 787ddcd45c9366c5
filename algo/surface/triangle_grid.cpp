#include "algo/surface/triangle_grid.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "algo/core/assert.h"

namespace fm {
namespace {

std::int32_t cell_index(double g) { return static_cast<std::int32_t>(std::floor(g)); }

}  // namespace

TriangleGrid::TriangleGrid(const TriMesh& mesh, double cell_m) : mesh_(&mesh) {
  FM_ASSERT(mesh.num_faces() > 0, "TriangleGrid: empty mesh");
  Vec3 lo = mesh.vertices[0], hi = mesh.vertices[0];
  for (const Vec3& v : mesh.vertices) lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
  double cell = cell_m > 0.0 ? cell_m : 2.0 * mean_edge_length(mesh);
  cell = std::max(cell, 1e-9);
  const Vec3 ext = hi - lo;
  while (((ext / cell).array().floor() + 1.0).prod() > 4e6) cell *= 1.25;
  origin_ = lo;
  cell_m_ = cell;
  nx_ = cell_index(ext.x() / cell) + 1, ny_ = cell_index(ext.y() / cell) + 1, nz_ = cell_index(ext.z() / cell) + 1;
  const std::size_t cells = ix(nx_) * ix(ny_) * ix(nz_);
  start_.assign(cells + 1, 0);
  // Two passes (count, then fill) over the cells of each triangle's bounding box.
  for (int pass = 0; pass < 2; ++pass) {
    for (std::size_t f = 0; f < mesh.num_faces(); ++f) {
      const Face& t = mesh.faces[f];
      const Vec3& a = mesh.vertices[ix(t[0])];
      const Vec3& b = mesh.vertices[ix(t[1])];
      const Vec3& c = mesh.vertices[ix(t[2])];
      const Vec3 g0 = (a.cwiseMin(b).cwiseMin(c) - origin_) / cell_m_, g1 = (a.cwiseMax(b).cwiseMax(c) - origin_) / cell_m_;
      const std::int32_t x0 = std::clamp(cell_index(g0.x()), 0, nx_ - 1), x1 = std::clamp(cell_index(g1.x()), 0, nx_ - 1);
      const std::int32_t y0 = std::clamp(cell_index(g0.y()), 0, ny_ - 1), y1 = std::clamp(cell_index(g1.y()), 0, ny_ - 1);
      const std::int32_t z0 = std::clamp(cell_index(g0.z()), 0, nz_ - 1), z1 = std::clamp(cell_index(g1.z()), 0, nz_ - 1);
      for (std::int32_t z = z0; z <= z1; ++z) {
        for (std::int32_t y = y0; y <= y1; ++y) {
          for (std::int32_t x = x0; x <= x1; ++x) {
            const std::size_t cidx = (ix(z) * ix(ny_) + ix(y)) * ix(nx_) + ix(x);
            if (pass == 0) {
              ++start_[cidx + 1];
            } else {
              faces_[ix(start_[cidx]++)] = static_cast<FaceId>(f);
            }
          }
        }
      }
    }
    if (pass == 0) {
      for (std::size_t i = 0; i < cells; ++i) start_[i + 1] += start_[i];
      faces_.resize(ix(start_[cells]));
    }
  }
  for (std::size_t i = cells; i > 0; --i) start_[i] = start_[i - 1];
  start_[0] = 0;
}

void TriangleGrid::scan_cell(std::int32_t cx, std::int32_t cy, std::int32_t cz, const Vec3& q,
                             ClosestPoint& best) const {
  if (cx < 0 || cy < 0 || cz < 0 || cx >= nx_ || cy >= ny_ || cz >= nz_) return;
  // A cell farther from q than the best so far holds no closer point of a triangle that is not
  // also registered in a nearer cell (a triangle is in every cell its box meets, so the cell of
  // its closest point is one of them): skipped, the result is the same.
  const Vec3 lo = origin_ + cell_m_ * Vec3(cx, cy, cz);
  const Vec3 gap = (lo - q).cwiseMax(q - lo - Vec3::Constant(cell_m_)).cwiseMax(0.0);
  if (gap.squaredNorm() > best.distance * best.distance) return;
  const std::size_t c = (ix(cz) * ix(ny_) + ix(cy)) * ix(nx_) + ix(cx);
  for (std::size_t i = ix(start_[c]); i < ix(start_[c + 1]); ++i) {
    const FaceId f = faces_[i];
    const Face& t = mesh_->faces[ix(f)];
    Vec3 bary;
    const Vec3 p = closest_point_on_triangle(q, mesh_->vertices[ix(t[0])], mesh_->vertices[ix(t[1])],
                                             mesh_->vertices[ix(t[2])], &bary);
    const double d = (p - q).norm();
    if (d < best.distance) best = ClosestPoint{SurfacePoint{f, bary}, p, d};
  }
}

bool TriangleGrid::closest_point(const Vec3& q, double max_distance_m, ClosestPoint& out) const {
  const Vec3 g = (q - origin_) / cell_m_;
  const std::int32_t cx = cell_index(g.x()), cy = cell_index(g.y()), cz = cell_index(g.z());
  // Distance from q to the faces of its own cell: the margin every shell adds to r * cell.
  const Vec3 frac = g - Vec3(cx, cy, cz);
  const double margin = cell_m_ * std::min({frac.x(), frac.y(), frac.z(), 1 - frac.x(), 1 - frac.y(), 1 - frac.z()});
  const std::int32_t r_max = std::max({cx, nx_ - 1 - cx, cy, ny_ - 1 - cy, cz, nz_ - 1 - cz, 0});
  ClosestPoint best;
  best.distance = std::numeric_limits<double>::infinity();
  for (std::int32_t r = 0; r <= r_max; ++r) {
    const double reach = r * cell_m_ + margin;  // no unscanned cell is closer than this
    if (reach - margin > max_distance_m + cell_m_) break;
    for (std::int32_t dz = -r; dz <= r; ++dz) {
      for (std::int32_t dy = -r; dy <= r; ++dy) {
        const bool face_yz = std::abs(dz) == r || std::abs(dy) == r;
        for (std::int32_t dx = -r; dx <= r; dx += (face_yz || dx == r) ? 1 : 2 * r) {
          scan_cell(cx + dx, cy + dy, cz + dz, q, best);
        }
      }
    }
    if (best.distance <= reach) break;
  }
  if (!(best.distance <= max_distance_m)) return false;
  out = best;
  return true;
}

}  // namespace fm
