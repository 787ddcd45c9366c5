#include "sim/scene_props.h"

#include <cmath>
#include <numbers>

#include "algo/core/assert.h"

namespace fm::sim {

TriMesh make_box(const Vec3& size_m) {
  const Vec3 h = 0.5 * size_m;
  TriMesh m;
  for (int i = 0; i < 8; ++i) {
    m.vertices.emplace_back((i & 1) ? h.x() : -h.x(), (i & 2) ? h.y() : -h.y(), (i & 4) ? h.z() : -h.z());
  }
  // Two triangles per side, counter-clockwise seen from outside.
  m.faces = {Face{0, 2, 3}, Face{0, 3, 1},   // -z
             Face{4, 5, 7}, Face{4, 7, 6},   // +z
             Face{0, 1, 5}, Face{0, 5, 4},   // -y
             Face{2, 6, 7}, Face{2, 7, 3},   // +y
             Face{0, 4, 6}, Face{0, 6, 2},   // -x
             Face{1, 3, 7}, Face{1, 7, 5}};  // +x
  return m;
}

TriMesh make_ellipsoid(const Vec3& semi_axes_m, int rings, int segments) {
  FM_ASSERT(rings >= 3 && segments >= 3, "make_ellipsoid: too few rings or segments");
  TriMesh m;
  m.vertices.emplace_back(0.0, semi_axes_m.y(), 0.0);  // top pole
  for (int r = 1; r < rings; ++r) {
    const double theta = std::numbers::pi * r / rings;
    for (int s = 0; s < segments; ++s) {
      const double phi = 2.0 * std::numbers::pi * s / segments;
      m.vertices.emplace_back(semi_axes_m.x() * std::sin(theta) * std::sin(phi), semi_axes_m.y() * std::cos(theta),
                              semi_axes_m.z() * std::sin(theta) * std::cos(phi));
    }
  }
  m.vertices.emplace_back(0.0, -semi_axes_m.y(), 0.0);  // bottom pole
  const auto at = [&](int r, int s) { return static_cast<VertexId>(1 + (r - 1) * segments + (s % segments)); };
  const auto bottom = static_cast<VertexId>(m.vertices.size() - 1);
  for (int s = 0; s < segments; ++s) {
    m.faces.push_back(Face{0, at(1, s), at(1, s + 1)});
    for (int r = 1; r + 1 < rings; ++r) {
      m.faces.push_back(Face{at(r, s), at(r + 1, s), at(r + 1, s + 1)});
      m.faces.push_back(Face{at(r, s), at(r + 1, s + 1), at(r, s + 1)});
    }
    m.faces.push_back(Face{at(rings - 1, s), bottom, at(rings - 1, s + 1)});
  }
  return m;
}

}  // namespace fm::sim
