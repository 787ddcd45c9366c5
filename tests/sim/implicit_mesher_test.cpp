// The lattice mesher of the foreign heads (sim/implicit_mesher.h) on analytic fields.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "algo/mesh/mesh_checks.h"
#include "algo/mesh/mesh_topology.h"
#include "sim/implicit_mesher.h"

namespace fm::sim {
namespace {

constexpr double kR = 0.05;

double sphere(const Vec3& p) { return p.norm() - kR; }

ImplicitMeshParams box(double cell) {
  ImplicitMeshParams p;
  p.box_min = Vec3::Constant(-0.07);
  p.box_max = Vec3::Constant(0.07);
  p.cell_m = cell;
  return p;
}

TEST(ImplicitMesher, SphereIsClosedManifoldAndOnTheSurface) {
  const TriMesh m = mesh_implicit(sphere, box(0.004));
  const MeshTopology topo(m);
  const MeshReport r = check_mesh(m, topo);
  EXPECT_EQ(r.components, 1);
  EXPECT_EQ(r.boundary_loops, 0);
  EXPECT_EQ(r.inconsistent_orientation_edges, 0);
  EXPECT_EQ(r.non_manifold_edges, 0);
  EXPECT_EQ(r.non_manifold_vertices, 0);
  EXPECT_EQ(r.degenerate_faces, 0);
  // Genus 0: V - E + F = 2, E = 3F / 2 for a closed triangle mesh.
  EXPECT_EQ(static_cast<long>(m.num_vertices()) - static_cast<long>(m.num_faces()) / 2, 2);
  double worst = 0.0;
  for (const Vec3& v : m.vertices) worst = std::max(worst, std::abs(v.norm() - kR));
  EXPECT_LT(worst, 1e-7);  // Newton onto the zero set: far below the lattice
  // An inscribed polyhedron with edges e loses about e^2 / (4 R^2) / 3 of the area (2nd order);
  // with edges below the 4 mm cell that is < 0.3 %, so 1 % would catch a hole or a flip.
  const double area = total_area(m), exact = 4.0 * std::numbers::pi * kR * kR;
  EXPECT_NEAR(area / exact, 1.0, 0.01);
  // Outward faces: the signed volume is positive and close to the ball's.
  double vol = 0.0;
  for (const Face& f : m.faces) vol += m.vertices[ix(f[0])].dot(m.vertices[ix(f[1])].cross(m.vertices[ix(f[2])])) / 6.0;
  EXPECT_NEAR(vol / (4.0 / 3.0 * std::numbers::pi * kR * kR * kR), 1.0, 0.015);
}

TEST(ImplicitMesher, IsDeterministicAndFollowsTheCellSize) {
  const TriMesh a = mesh_implicit(sphere, box(0.005)), b = mesh_implicit(sphere, box(0.005));
  ASSERT_EQ(a.num_vertices(), b.num_vertices());
  ASSERT_EQ(a.faces, b.faces);
  for (std::size_t i = 0; i < a.num_vertices(); ++i) ASSERT_EQ(a.vertices[i], b.vertices[i]);
  const TriMesh fine = mesh_implicit(sphere, box(0.0025));
  // Vertex count scales as 1 / cell^2 on a surface: halving the cell gives about 4x.
  const double ratio = static_cast<double>(fine.num_vertices()) / static_cast<double>(a.num_vertices());
  EXPECT_GT(ratio, 3.0);
  EXPECT_LT(ratio, 5.5);
  EXPECT_LT(mean_edge_length(a), 0.005);  // edges are shorter than the cell
}

TEST(ImplicitMesher, MappedLatticeIsFineWhereTheMapIsTheIdentity) {
  ImplicitMeshParams p = box(0.004);
  // Identity for z > 0, stretched twice along z below: coarse on the lower half of the sphere.
  p.lattice_to_space = [](const Vec3& u) { return u.z() > 0.0 ? u : Vec3(u.x(), u.y(), 2.0 * u.z()); };
  p.box_min.z() = -0.04;
  const TriMesh m = mesh_implicit(sphere, p);
  const MeshTopology topo(m);
  const MeshReport r = check_mesh(m, topo);
  EXPECT_TRUE(r.is_manifold());
  EXPECT_EQ(r.boundary_loops, 0);
  EXPECT_EQ(r.components, 1);
  EXPECT_EQ(r.inconsistent_orientation_edges, 0);
  int upper = 0, lower = 0;
  double worst = 0.0;
  for (const Vec3& v : m.vertices) {
    worst = std::max(worst, std::abs(v.norm() - kR));
    if (v.z() > 0.01) ++upper;
    if (v.z() < -0.01) ++lower;
  }
  EXPECT_LT(worst, 1e-6);
  EXPECT_GT(upper, lower * 13 / 10);  // the same area, fewer vertices where the lattice is stretched
}

}  // namespace
}  // namespace fm::sim
