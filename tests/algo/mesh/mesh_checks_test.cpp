#include "algo/mesh/mesh_checks.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "tests/support/shapes.h"

namespace fm {
namespace {

MeshReport report_of(const TriMesh& m) { return check_mesh(m, MeshTopology(m)); }

TEST(MeshChecks, CleanDiskPasses) {
  const MeshReport r = report_of(test::make_plane_disk(0.05, 0.004));
  EXPECT_TRUE(r.is_clean_face_mesh()) << r.summary();
}

TEST(MeshChecks, ClosedSphereIsManifoldButNotAFaceScan) {
  const MeshReport r = report_of(test::make_icosphere(0.1, 2));
  EXPECT_TRUE(r.is_manifold());
  EXPECT_EQ(r.boundary_loops, 0);
  EXPECT_FALSE(r.is_clean_face_mesh());
}

TEST(MeshChecks, ThreeFacesOnOneEdgeIsNonManifold) {
  TriMesh m;
  m.vertices = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, -1, 0), Vec3(0, 0, 1)};
  m.faces = {Face{0, 1, 2}, Face{1, 0, 3}, Face{0, 1, 4}};
  const MeshReport r = report_of(m);
  EXPECT_EQ(r.non_manifold_edges, 1);
  EXPECT_FALSE(r.is_manifold());
}

TEST(MeshChecks, BowtieVertexIsNonManifold) {
  TriMesh m;
  m.vertices = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(1, 1, 0), Vec3(-1, 0, 0), Vec3(-1, -1, 0)};
  m.faces = {Face{0, 1, 2}, Face{0, 3, 4}};
  const MeshReport r = report_of(m);
  EXPECT_EQ(r.non_manifold_edges, 0);
  EXPECT_EQ(r.non_manifold_vertices, 1);
  EXPECT_FALSE(r.is_manifold());
}

TEST(MeshChecks, DetectsFlippedDuplicateAndDegenerateFaces) {
  TriMesh m = test::make_plane_grid(0.02, 0.005);
  const auto clean = report_of(m);
  ASSERT_TRUE(clean.is_clean_face_mesh()) << clean.summary();

  TriMesh flipped = m;
  std::swap(flipped.faces[7][0], flipped.faces[7][1]);
  EXPECT_GT(report_of(flipped).inconsistent_orientation_edges, 0);

  TriMesh dup_face = m;
  dup_face.faces.push_back(dup_face.faces[3]);
  EXPECT_EQ(report_of(dup_face).duplicate_faces, 1);

  TriMesh dup_vertex = m;
  dup_vertex.vertices.push_back(dup_vertex.vertices[5]);
  const auto r = report_of(dup_vertex);
  EXPECT_EQ(r.duplicate_vertices, 1);
  EXPECT_EQ(r.unreferenced_vertices, 1);

  TriMesh degenerate = m;
  const auto n = static_cast<VertexId>(degenerate.vertices.size());
  degenerate.vertices.push_back(degenerate.vertices[0] + Vec3(0.01, 0, 0));
  degenerate.vertices.push_back(degenerate.vertices[0] + Vec3(0.02, 0, 0));
  degenerate.faces.push_back(Face{0, n, n + 1});  // collinear: zero area
  degenerate.faces.push_back(Face{1, 1, 2});      // repeated index
  EXPECT_EQ(report_of(degenerate).degenerate_faces, 2);
}

TEST(MeshChecks, ValidateRejectsBadIndicesAndNonFiniteCoordinates) {
  TriMesh m = test::make_plane_grid(0.02, 0.005);
  EXPECT_TRUE(validate_mesh_indices(m).ok());
  TriMesh bad_index = m;
  bad_index.faces[2][1] = static_cast<VertexId>(m.vertices.size());
  const Status s = validate_mesh_indices(bad_index);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().message.find("face 2"), std::string::npos);
  TriMesh nan = m;
  nan.vertices[4].y() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(validate_mesh_indices(nan).ok());
}

}  // namespace
}  // namespace fm
