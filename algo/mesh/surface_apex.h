// The apex of a surface along a direction, below the vertex spacing (issue 14: the nose tip and
// the eyes' apices on a scan). The most anterior vertex of a broad top is a poor estimate of its
// apex: it is quantised to the vertices, and where the top is flat (a foreign nose's tip has
// curvature radii of 25-30 mm along the face's height) a height change of 0.05 mm moves it by
// sqrt(2 R dh) = 1.7 mm. Two reconstructions of one recording whose Poisson lattices differ by a
// fraction of a cell put it 1.0 mm apart on average (foreign scans, p90 2.0 mm); the apex of a
// paraboloid fitted about it, 0.36 mm (sigma 2 mm).
//
// The fit: h = c0 + c1 u + c2 v + c3 u^2 + c4 uv + c5 v^2, with (u, v) across `dir` and h along
// it, by least squares weighted exp(-r^2 / 2 sigma^2) over the vertices within 2 sigma of the
// current centre across `dir` and within 2 sigma of it along `dir` (the front surface, not the
// far side of a thin part); its maximum is the next centre, three times from `top`.
#pragma once

#include <cstdint>
#include <optional>
#include <span>

#include "algo/mesh/tri_mesh.h"

namespace fm {

// The apex (a point of the fitted paraboloid, within its fit's error of the surface) or nullopt:
// fewer than 12 vertices in the patch, a paraboloid with no maximum (a saddle, a plane, a
// valley), or an apex that leaves the patch (a step farther than sigma, or farther than 2 sigma
// from `top` across `dir`). `skip` (empty, or one flag per vertex) leaves vertices out, e.g. the
// mesh boundary's. Pre: sigma > 0, dir non-zero. O(#vertices) per step; allocates nothing.
std::optional<Vec3> paraboloid_apex(std::span<const Vec3> vertices, std::span<const std::uint8_t> skip, const Vec3& top,
                                    const Vec3& dir, double sigma);

}  // namespace fm
