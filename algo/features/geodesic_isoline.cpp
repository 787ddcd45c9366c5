#include "algo/features/geodesic_isoline.h"

#include <algorithm>
#include <array>
#include <cmath>

namespace fm {
namespace {

// A value equal to the level counts as above it, so that every crossing is found exactly once.
bool above(double value, double level) { return !(value < level); }

Vec3 crossing(const Vec3& p, const Vec3& q, double fp, double fq, double level) {
  if (!std::isfinite(fq)) return q;  // only reached when the field was cut short: clamp to the vertex
  return p + (level - fp) / (fq - fp) * (q - p);
}

}  // namespace

void isoline_lengths(const TriMesh& mesh, const std::vector<double>& field, std::span<const double> levels,
                     std::span<double> lengths) {
  std::fill(lengths.begin(), lengths.end(), 0.0);
  for (const Face& f : mesh.faces) {
    const std::array<double, 3> d{field[ix(f[0])], field[ix(f[1])], field[ix(f[2])]};
    const double lo = std::min({d[0], d[1], d[2]});
    const double hi = std::max({d[0], d[1], d[2]});
    auto it = std::upper_bound(levels.begin(), levels.end(), lo);
    for (; it != levels.end() && *it <= hi; ++it) {
      const double level = *it;
      std::array<Vec3, 2> ends;
      int n = 0;
      for (std::size_t k = 0; k < 3 && n < 2; ++k) {
        const std::size_t k1 = (k + 1) % 3;
        if (above(d[k], level) == above(d[k1], level)) continue;
        const bool k_low = !above(d[k], level);
        const std::size_t a = k_low ? k : k1, b = k_low ? k1 : k;
        ends[static_cast<std::size_t>(n++)] =
            crossing(mesh.vertices[ix(f[a])], mesh.vertices[ix(f[b])], d[a], d[b], level);
      }
      if (n == 2) lengths[static_cast<std::size_t>(it - levels.begin())] += (ends[1] - ends[0]).norm();
    }
  }
}

}  // namespace fm
