#include "algo/mesh/mesh_topology.h"

#include <gtest/gtest.h>

#include "tests/support/shapes.h"

namespace fm {
namespace {

TriMesh tetrahedron() {
  TriMesh m;
  m.vertices = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)};
  m.faces = {Face{0, 2, 1}, Face{0, 1, 3}, Face{1, 2, 3}, Face{0, 3, 2}};
  return m;
}

TEST(MeshTopology, ClosedTetrahedronHasSixEdgesNoBoundaryOneComponent) {
  const TriMesh m = tetrahedron();
  const MeshTopology t(m);
  EXPECT_EQ(t.edges().size(), 6u);
  EXPECT_TRUE(t.boundary_loops().empty());
  EXPECT_EQ(t.num_components(), 1);
  for (const Edge& e : t.edges()) EXPECT_EQ(e.face_count, 2);
  EXPECT_EQ(t.vertex_neighbors(0).size(), 3u);
  EXPECT_EQ(t.vertex_faces(3).size(), 3u);
  EXPECT_GE(t.find_edge(2, 3), 0);
  EXPECT_EQ(t.find_edge(2, 3), t.find_edge(3, 2));
}

TEST(MeshTopology, OpenTetrahedronHasOneBoundaryLoopFollowingFaceOrientation) {
  TriMesh m = tetrahedron();
  m.faces.pop_back();  // remove face {0,3,2}: the hole is the triangle 0-3-2
  const MeshTopology t(m);
  ASSERT_EQ(t.boundary_loops().size(), 1u);
  const auto& loop = t.boundary_loops()[0];
  ASSERT_EQ(loop.size(), 3u);
  // The removed face traversed 0->3->2; the remaining faces traverse those edges backwards,
  // so the loop (face on its left) runs 0 -> 2 -> 3.
  EXPECT_EQ(loop[0], 0);
  EXPECT_EQ(loop[1], 2);
  EXPECT_EQ(loop[2], 3);
  EXPECT_TRUE(t.is_boundary_vertex(3));
  EXPECT_FALSE(t.is_boundary_vertex(1));
}

TEST(MeshTopology, DisjointPiecesAreSeparateComponents) {
  TriMesh m;
  m.vertices = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(5, 0, 0), Vec3(6, 0, 0), Vec3(5, 1, 0)};
  m.faces = {Face{3, 4, 5}, Face{0, 1, 2}};
  const MeshTopology t(m);
  EXPECT_EQ(t.num_components(), 2);
  EXPECT_EQ(t.face_component()[0], 0);  // numbered by smallest face id
  EXPECT_EQ(t.face_component()[1], 1);
  EXPECT_EQ(t.boundary_loops().size(), 2u);
}

TEST(MeshTopology, GridHasOneLoopAndEulerCharacteristicOne) {
  const TriMesh m = test::make_plane_grid(0.05, 0.005);
  const MeshTopology t(m);
  EXPECT_EQ(t.boundary_loops().size(), 1u);
  EXPECT_EQ(t.num_components(), 1);
  const auto chi = static_cast<long>(m.num_vertices()) - static_cast<long>(t.edges().size()) +
                   static_cast<long>(m.num_faces());
  EXPECT_EQ(chi, 1);  // a disk
}

TEST(MeshTopology, OpenCylinderHasTwoLoops) {
  const TriMesh m = test::make_open_cylinder(0.05, 0.1, 0.005);
  const MeshTopology t(m);
  EXPECT_EQ(t.boundary_loops().size(), 2u);
  EXPECT_EQ(t.num_components(), 1);
}

}  // namespace
}  // namespace fm
