#include "algo/mesh/closest_point.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "algo/core/assert.h"

namespace fm {

Vec3 closest_point_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c, Vec3* bary) {
  // Voronoi-region walk of Ericson, Real-Time Collision Detection, 5.1.5.
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) {
    *bary = {1.0, 0.0, 0.0};
    return a;
  }
  const Vec3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) {
    *bary = {0.0, 1.0, 0.0};
    return b;
  }
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) {
    const double v = d1 / (d1 - d3);
    *bary = {1.0 - v, v, 0.0};
    return a + v * ab;
  }
  const Vec3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) {
    *bary = {0.0, 0.0, 1.0};
    return c;
  }
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) {
    const double w = d2 / (d2 - d6);
    *bary = {1.0 - w, 0.0, w};
    return a + w * ac;
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    *bary = {0.0, 1.0 - w, w};
    return b + w * (c - b);
  }
  const double denom = 1.0 / (va + vb + vc);
  const double v = vb * denom, w = vc * denom;
  *bary = {1.0 - v - w, v, w};
  return a + ab * v + ac * w;
}

ClosestPoint closest_point_on_mesh(const TriMesh& mesh, const Vec3& p) {
  FM_ASSERT(!mesh.faces.empty(), "closest_point_on_mesh needs a face");
  ClosestPoint best;
  double best_d2 = std::numeric_limits<double>::infinity();
  for (std::size_t f = 0; f < mesh.num_faces(); ++f) {
    const Face& face = mesh.faces[f];
    const Vec3& a = mesh.vertices[ix(face[0])];
    const Vec3& b = mesh.vertices[ix(face[1])];
    const Vec3& c = mesh.vertices[ix(face[2])];
    // Cheap reject: the triangle's bounding box is already farther than the best so far.
    const Vec3 lo = a.cwiseMin(b).cwiseMin(c), hi = a.cwiseMax(b).cwiseMax(c);
    const Vec3 out = (lo - p).cwiseMax(p - hi).cwiseMax(0.0);
    if (out.squaredNorm() >= best_d2) continue;
    Vec3 bary;
    const Vec3 q = closest_point_on_triangle(p, a, b, c, &bary);
    const double d2 = (q - p).squaredNorm();
    if (d2 < best_d2) {
      best_d2 = d2;
      best.where = {static_cast<FaceId>(f), bary};
      best.position = q;
    }
  }
  best.distance = std::sqrt(best_d2);
  return best;
}

}  // namespace fm
