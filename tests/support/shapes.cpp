#include "tests/support/shapes.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <random>
#include <span>
#include <utility>

#include "algo/core/assert.h"

namespace fm::test {
namespace {

constexpr double kPi = std::numbers::pi;

VertexId add_vertex(TriMesh& mesh, const Vec3& p) {
  mesh.vertices.push_back(p);
  return static_cast<VertexId>(mesh.vertices.size() - 1);
}

int round_count(double x, int at_least) { return std::max(at_least, static_cast<int>(std::lround(x))); }

// Joins two closed rings of vertices with one strip of triangles, always taking the shorter of
// the two possible diagonals (a greedy Delaunay-like zipper, so rings may differ in count).
// Ring `a` is the inner one (towards the pole or the top); faces (a_i, b_j, b_j+1) and
// (a_i, b_j, a_i+1) face outwards when (b - a) x (ring direction) points outwards.
void stitch_rings(TriMesh& mesh, std::span<const VertexId> a, std::span<const VertexId> b) {
  const std::size_t m = a.size(), n = b.size();
  const auto pos = [&](VertexId v) -> const Vec3& { return mesh.vertices[ix(v)]; };
  std::size_t start = 0;  // the vertex of b across from a[0]
  for (std::size_t j = 1; j < n; ++j) {
    if ((pos(b[j]) - pos(a[0])).squaredNorm() < (pos(b[start]) - pos(a[0])).squaredNorm()) start = j;
  }
  // A ring of one vertex is a pole: it never advances (that would make a degenerate face).
  std::size_t ia = m == 1 ? 1 : 0, ib = n == 1 ? 1 : 0;
  while (ia < m || ib < n) {
    const VertexId ca = a[ia % m], na = a[(ia + 1) % m];
    const VertexId cb = b[(start + ib) % n], nb = b[(start + ib + 1) % n];
    const bool advance_b =
        ia == m || (ib < n && (pos(nb) - pos(ca)).squaredNorm() < (pos(na) - pos(cb)).squaredNorm());
    if (advance_b) {
      mesh.faces.push_back({ca, cb, nb});
      ++ib;
    } else {
      mesh.faces.push_back({ca, cb, na});
      ++ia;
    }
  }
}

// Appends a ring of `count` vertices p(phi) at phi = phase + 2 pi j / count.
template <typename F>
std::vector<VertexId> add_ring(TriMesh& mesh, int count, double phase, F&& p) {
  std::vector<VertexId> ring;
  ring.reserve(static_cast<std::size_t>(count));
  for (int j = 0; j < count; ++j) {
    const double phi = phase + 2.0 * kPi * static_cast<double>(j) / static_cast<double>(count);
    ring.push_back(add_vertex(mesh, p(phi)));
  }
  return ring;
}

// The 12 vertices and 20 outward faces of the unit icosahedron.
TriMesh unit_icosahedron() {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  TriMesh ico;
  const double c[12][3] = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                           {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  for (const auto& v : c) ico.vertices.push_back(Vec3(v[0], v[1], v[2]).normalized());
  ico.faces = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
               {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
               {3, 8, 9},  {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  for (Face& f : ico.faces) {  // enforce outward orientation rather than trust the table
    const Vec3 &a = ico.vertices[ix(f[0])], &b = ico.vertices[ix(f[1])], &cc = ico.vertices[ix(f[2])];
    if ((b - a).cross(cc - a).dot(a + b + cc) < 0.0) std::swap(f[1], f[2]);
  }
  return ico;
}

// Vertex numbering of the frequency-n lattice shared between faces: the 12 corners, then the
// n-1 inner points of every icosahedron edge, then the inner points of every face.
class GeodesicLattice {
 public:
  GeodesicLattice(const TriMesh& ico, int n) : ico_(ico), n_(n) {
    for (const Face& f : ico.faces) {
      for (int k = 0; k < 3; ++k) {
        const VertexId u = f[ix(k)], v = f[ix((k + 1) % 3)];
        edge_base_.emplace(std::minmax(u, v), 0);
      }
    }
    VertexId next = 12;
    for (auto& [edge, base] : edge_base_) {  // std::map: numbered in sorted edge order
      base = next;
      next += n - 1;
    }
    face_base_ = next;
  }

  // Index of the lattice point with weights (n - i - j, i, j) on the corners of face f.
  VertexId index(std::size_t f, int i, int j) const {
    const Face& c = ico_.faces[f];
    const int w[3] = {n_ - i - j, i, j};
    for (int k = 0; k < 3; ++k) {
      if (w[k] == n_) return c[ix(k)];
    }
    for (int k = 0; k < 3; ++k) {
      if (w[k] != 0) continue;  // on the edge opposite corner k
      const VertexId u = c[ix((k + 1) % 3)], v = c[ix((k + 2) % 3)];
      const int weight_of_max = u > v ? w[(k + 1) % 3] : w[(k + 2) % 3];
      return edge_base_.at(std::minmax(u, v)) + weight_of_max - 1;
    }
    const int inner_per_face = (n_ - 1) * (n_ - 2) / 2;
    // Rows i = 1..n-2 hold j = 1..n-1-i inner points.
    const int before_row = (i - 1) * (n_ - 1) - (i - 1) * i / 2;
    return face_base_ + static_cast<VertexId>(f) * inner_per_face + before_row + (j - 1);
  }

  std::size_t num_vertices() const {
    return ix(face_base_) + 20 * ix((n_ - 1) * (n_ - 2) / 2);
  }

 private:
  const TriMesh& ico_;
  int n_;
  std::map<std::pair<VertexId, VertexId>, VertexId> edge_base_;
  VertexId face_base_ = 0;
};

// Area-weighted vertex normals (unnormalised sums of face normals).
std::vector<Vec3> vertex_normals(const TriMesh& mesh) {
  std::vector<Vec3> normals(mesh.vertices.size(), Vec3::Zero());
  for (const Face& f : mesh.faces) {
    const Vec3& a = mesh.vertices[ix(f[0])];
    const Vec3 n = (mesh.vertices[ix(f[1])] - a).cross(mesh.vertices[ix(f[2])] - a);
    for (VertexId v : f) normals[ix(v)] += n;
  }
  return normals;
}

// Uniform in [-1, 1] from raw mt19937 output (specified bit for bit by the standard, unlike
// std::uniform_real_distribution).
double uniform_pm1(std::mt19937& rng) { return static_cast<double>(rng()) / 2147483647.5 - 1.0; }

}  // namespace

TriMesh make_plane_disk(double radius_m, double edge_m) {
  FM_ASSERT(radius_m > 0.0 && edge_m > 0.0 && edge_m <= radius_m, "make_plane_disk: bad size");
  const int rings = round_count(radius_m / edge_m, 1);
  TriMesh mesh;
  std::vector<VertexId> inner = {add_vertex(mesh, Vec3::Zero())};
  for (int k = 1; k <= rings; ++k) {
    const double r = radius_m * static_cast<double>(k) / static_cast<double>(rings);
    std::vector<VertexId> outer =
        add_ring(mesh, 6 * k, 0.0, [r](double phi) -> Vec3 { return Vec3(r * std::cos(phi), r * std::sin(phi), 0.0); });
    stitch_rings(mesh, inner, outer);
    inner = std::move(outer);
  }
  return mesh;
}

TriMesh make_plane_grid(double half_size_m, double edge_m) {
  FM_ASSERT(half_size_m > 0.0 && edge_m > 0.0, "make_plane_grid: bad size");
  const int n = round_count(2.0 * half_size_m / edge_m, 1);
  const auto at = [n](int i, int j) { return static_cast<VertexId>(j * (n + 1) + i); };
  TriMesh mesh;
  for (int j = 0; j <= n; ++j) {
    for (int i = 0; i <= n; ++i) {
      const double s = 2.0 * half_size_m / static_cast<double>(n);
      mesh.vertices.emplace_back(-half_size_m + s * i, -half_size_m + s * j, 0.0);
    }
  }
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const VertexId v00 = at(i, j), v10 = at(i + 1, j), v01 = at(i, j + 1), v11 = at(i + 1, j + 1);
      if ((i + j) % 2 == 0) {
        mesh.faces.push_back({v00, v10, v11});
        mesh.faces.push_back({v00, v11, v01});
      } else {
        mesh.faces.push_back({v00, v10, v01});
        mesh.faces.push_back({v10, v11, v01});
      }
    }
  }
  return mesh;
}

TriMesh make_geodesic_sphere(double radius_m, int frequency) {
  FM_ASSERT(radius_m > 0.0 && frequency >= 1 && frequency <= 2000, "make_geodesic_sphere: bad args");
  const TriMesh ico = unit_icosahedron();
  const GeodesicLattice lattice(ico, frequency);
  const double n = static_cast<double>(frequency);
  TriMesh mesh;
  mesh.vertices.resize(lattice.num_vertices());
  for (std::size_t f = 0; f < ico.faces.size(); ++f) {
    const Vec3& a = ico.vertices[ix(ico.faces[f][0])];
    const Vec3& b = ico.vertices[ix(ico.faces[f][1])];
    const Vec3& c = ico.vertices[ix(ico.faces[f][2])];
    for (int i = 0; i <= frequency; ++i) {
      for (int j = 0; i + j <= frequency; ++j) {
        // Shared points get the same value from either face: the sum is symmetric up to the
        // order of two additions, and the last write wins deterministically.
        const Vec3 p = (static_cast<double>(frequency - i - j) * a + static_cast<double>(i) * b +
                        static_cast<double>(j) * c) / n;
        mesh.vertices[ix(lattice.index(f, i, j))] = radius_m * p.normalized();
      }
    }
    for (int i = 0; i < frequency; ++i) {
      for (int j = 0; i + j < frequency; ++j) {
        mesh.faces.push_back({lattice.index(f, i, j), lattice.index(f, i + 1, j), lattice.index(f, i, j + 1)});
        if (i + j + 1 < frequency) {
          mesh.faces.push_back(
              {lattice.index(f, i + 1, j), lattice.index(f, i + 1, j + 1), lattice.index(f, i, j + 1)});
        }
      }
    }
  }
  return mesh;
}

TriMesh make_icosphere(double radius_m, int subdivisions) {
  FM_ASSERT(subdivisions >= 0 && subdivisions <= 10, "make_icosphere: subdivisions out of range");
  return make_geodesic_sphere(radius_m, 1 << subdivisions);
}

TriMesh make_sphere_with_edge(double radius_m, double target_edge_m) {
  FM_ASSERT(radius_m > 0.0 && target_edge_m > 0.0, "make_sphere_with_edge: bad args");
  // 20 n^2 near-equilateral triangles cover 4 pi R^2: mean edge = sqrt(16 pi / (20 sqrt 3)) R / n.
  const double edge_per_frequency = std::sqrt(16.0 * kPi / (20.0 * std::sqrt(3.0))) * radius_m;
  const int n = std::clamp(round_count(edge_per_frequency / target_edge_m, 1), 1, 2000);
  return make_geodesic_sphere(radius_m, n);
}

TriMesh make_open_cylinder(double radius_m, double height_m, double edge_m) {
  FM_ASSERT(radius_m > 0.0 && height_m > 0.0 && edge_m > 0.0, "make_open_cylinder: bad size");
  const int segments = round_count(2.0 * kPi * radius_m / edge_m, 3);
  const double step = 2.0 * kPi / static_cast<double>(segments);
  const double chord = 2.0 * radius_m * std::sin(step / 2.0);
  const int intervals = round_count(height_m / (chord * std::sqrt(3.0) / 2.0), 1);
  TriMesh mesh;
  std::vector<VertexId> upper;
  for (int k = 0; k <= intervals; ++k) {  // from the top down, so stitch_rings faces outwards
    const double y = height_m / 2.0 - height_m * static_cast<double>(k) / static_cast<double>(intervals);
    std::vector<VertexId> ring = add_ring(mesh, segments, (k % 2) * step / 2.0, [&](double phi) -> Vec3 {
      return Vec3(radius_m * std::sin(phi), y, radius_m * std::cos(phi));
    });
    if (k > 0) stitch_rings(mesh, upper, ring);
    upper = std::move(ring);
  }
  return mesh;
}

TriMesh make_sphere_cap(double radius_m, double cap_angle_rad, double edge_m) {
  FM_ASSERT(radius_m > 0.0 && edge_m > 0.0 && cap_angle_rad > 0.0 && cap_angle_rad < kPi,
            "make_sphere_cap: bad args");
  const int rings = round_count(radius_m * cap_angle_rad / edge_m, 1);
  const double d_theta = cap_angle_rad / static_cast<double>(rings);
  TriMesh mesh;
  std::vector<VertexId> inner = {add_vertex(mesh, Vec3(0.0, 0.0, radius_m))};
  for (int k = 1; k <= rings; ++k) {
    const double theta = d_theta * static_cast<double>(k);
    const int count = round_count(2.0 * kPi * std::sin(theta) / d_theta, 3);
    std::vector<VertexId> outer = add_ring(mesh, count, 0.0, [&](double phi) -> Vec3 {  // not an Eigen expression
      return radius_m * Vec3(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta));
    });
    stitch_rings(mesh, inner, outer);
    inner = std::move(outer);
  }
  return mesh;
}

void jitter_vertices(TriMesh& mesh, double amplitude_m, unsigned seed) {
  std::mt19937 rng(seed);
  const std::vector<Vec3> normals = vertex_normals(mesh);
  for (std::size_t v = 0; v < mesh.vertices.size(); ++v) {
    Vec3 d;
    for (int k = 0; k < 3; ++k) d[k] = amplitude_m * uniform_pm1(rng);
    const double len = normals[v].norm();
    if (len > 0.0) {
      const Vec3 n = normals[v] / len;
      d -= d.dot(n) * n;  // tangential only: the vertex slides along the surface
    }
    mesh.vertices[v] += d;
  }
}

double min_angle(const TriMesh& mesh) {
  double smallest = kPi;
  for (const Face& f : mesh.faces) {
    for (std::size_t k = 0; k < 3; ++k) {
      const Vec3& o = mesh.vertices[ix(f[k])];
      const Vec3 u = mesh.vertices[ix(f[(k + 1) % 3])] - o, v = mesh.vertices[ix(f[(k + 2) % 3])] - o;
      smallest = std::min(smallest, std::atan2(u.cross(v).norm(), u.dot(v)));
    }
  }
  return smallest;
}

}  // namespace fm::test
