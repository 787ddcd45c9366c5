#include "algo/surface/smooth_mesh.h"

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

#include <gtest/gtest.h>

#include "algo/mesh/mesh_checks.h"
#include "algo/mesh/mesh_topology.h"
#include "tests/support/shapes.h"

namespace fm {
namespace {

double area(const TriMesh& m) {
  double a = 0.0;
  for (std::size_t f = 0; f < m.num_faces(); ++f) a += face_area(m, static_cast<FaceId>(f));
  return a;
}

double mean_radius(const TriMesh& m) {
  double r = 0.0;
  for (const Vec3& v : m.vertices) r += v.norm();
  return r / static_cast<double>(m.num_vertices());
}

// A sphere (R = 80 mm, ~1.2 mm edges) whose vertices are jittered along the radius by sd 0.3 mm
// (facet noise, as marching tetrahedra leaves it): the facets tilt by ~0.3 sqrt(2) / 1.2 rad,
// so the area is inflated by about half the mean squared tilt, several per cent. Taubin
// smoothing must take most of that inflation away without shrinking the sphere: its gain at the
// sphere's own (lowest) frequency is 1 to second order, (1 - lambda k)(1 - mu k) with k ~ e^2/R^2.
TEST(SmoothTaubin, RemovesFacetNoiseWithoutShrinking) {
  const double R = 0.08;
  TriMesh m = test::make_geodesic_sphere(R, 64);
  std::mt19937 rng(3);
  std::normal_distribution<double> jitter(0.0, 0.0003);
  for (Vec3& v : m.vertices) v *= 1.0 + jitter(rng) / R;
  const double exact = 4.0 * std::numbers::pi * R * R;
  const double before = area(m) / exact - 1.0;
  smooth_taubin(m);
  const double after = area(m) / exact - 1.0;
  std::printf("area excess %.2f %% -> %.2f %%, mean radius %+.4f mm\n", 100 * before, 100 * after,
              (mean_radius(m) - R) * 1e3);
  EXPECT_GT(before, 0.02);
  EXPECT_LT(after, before / 4.0);
  EXPECT_NEAR(mean_radius(m), R, 0.05e-3);  // a sixth of the jitter
  EXPECT_TRUE(check_mesh(m, MeshTopology(m)).is_manifold());
}

// The border of a trimmed mesh stays put (it is where the observation ends).
TEST(SmoothTaubin, BoundaryVerticesDoNotMove) {
  TriMesh cap = test::make_geodesic_sphere(0.05, 16);
  TriMesh half;
  std::vector<VertexId> remap(cap.num_vertices(), -1);
  for (const Face& f : cap.faces) {
    if (cap.vertices[ix(f[0])].z() < 0 || cap.vertices[ix(f[1])].z() < 0 || cap.vertices[ix(f[2])].z() < 0) continue;
    Face g{};
    for (int k = 0; k < 3; ++k) {
      const VertexId v = f[static_cast<std::size_t>(k)];
      if (remap[ix(v)] < 0) {
        remap[ix(v)] = static_cast<VertexId>(half.vertices.size());
        half.vertices.push_back(cap.vertices[ix(v)]);
      }
      g[static_cast<std::size_t>(k)] = remap[ix(v)];
    }
    half.faces.push_back(g);
  }
  const MeshTopology topo(half);
  const TriMesh before = half;
  smooth_taubin(half);
  int boundary = 0;
  for (std::size_t v = 0; v < half.num_vertices(); ++v) {
    if (!topo.is_boundary_vertex(static_cast<VertexId>(v))) continue;
    ++boundary;
    EXPECT_EQ(half.vertices[v], before.vertices[v]);
  }
  EXPECT_GT(boundary, 20);
}

}  // namespace
}  // namespace fm
