// Tests of the analytic test shapes (tests/support/shapes.h) and of the procedural head
// (sim/simple_head.h). The shape tests live here because this is the suite that owns them.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>

#include "algo/mesh/closest_point.h"
#include "algo/mesh/mesh_checks.h"
#include "algo/mesh/mesh_topology.h"
#include "sim/simple_head.h"
#include "tests/support/shapes.h"

namespace fm {
namespace {

using test::min_angle;


MeshReport report(const TriMesh& mesh) { return check_mesh(mesh, MeshTopology(mesh)); }

Vec3 face_normal(const TriMesh& mesh, const Face& f) {
  const Vec3& a = mesh.vertices[ix(f[0])];
  return (mesh.vertices[ix(f[1])] - a).cross(mesh.vertices[ix(f[2])] - a);
}

Vec3 centroid(const TriMesh& mesh, const Face& f) {
  return (mesh.vertices[ix(f[0])] + mesh.vertices[ix(f[1])] + mesh.vertices[ix(f[2])]) / 3.0;
}

double max_edge_length(const TriMesh& mesh) {
  double longest = 0.0;
  for (const Face& f : mesh.faces) {
    for (std::size_t k = 0; k < 3; ++k) {
      longest = std::max(longest, (mesh.vertices[ix(f[k])] - mesh.vertices[ix(f[(k + 1) % 3])]).norm());
    }
  }
  return longest;
}

// Volume enclosed by a closed mesh (divergence theorem); positive iff the faces point outwards.
double signed_volume(const TriMesh& mesh) {
  double six_v = 0.0;
  for (const Face& f : mesh.faces) {
    six_v += mesh.vertices[ix(f[0])].dot(mesh.vertices[ix(f[1])].cross(mesh.vertices[ix(f[2])]));
  }
  return six_v / 6.0;
}

// A triangle whose vertices lie on a sphere of radius R and whose edges are at most e is at
// least sqrt(R^2 - e^2 / 3) from the centre (its circumradius is at most e / sqrt 3), so the
// inscribed polyhedron's area is between (1 - e^2 / (3 R^2)) and 1 times the sphere's area.
double inscribed_area_factor(double radius, double max_edge) {
  return 1.0 - max_edge * max_edge / (3.0 * radius * radius);
}

void expect_on_sphere(const TriMesh& mesh, double radius) {
  for (const Vec3& v : mesh.vertices) ASSERT_NEAR(v.norm(), radius, 1e-12 * radius);
}

// ---------------------------------------------------------------- shapes

TEST(Shapes, PlaneDiskIsTheInscribedPolygon) {
  const double r = 0.05, e = 0.002;
  const TriMesh disk = test::make_plane_disk(r, e);
  EXPECT_TRUE(report(disk).is_clean_face_mesh()) << report(disk).summary();
  const int rings = 25;  // round(r / e)
  EXPECT_EQ(disk.num_vertices(), static_cast<std::size_t>(1 + 3 * rings * (rings + 1)));
  const double n = 6.0 * rings;  // vertices on the boundary circle
  EXPECT_NEAR(total_area(disk), 0.5 * n * r * r * std::sin(2.0 * std::numbers::pi / n), 1e-12);
  EXPECT_LT(total_area(disk), std::numbers::pi * r * r);
  EXPECT_GT(total_area(disk), std::numbers::pi * r * r * (1.0 - std::pow(2.0 * std::numbers::pi / n, 2) / 6.0));
  for (const Face& f : disk.faces) ASSERT_GT(face_normal(disk, f).z(), 0.0);
  EXPECT_NEAR(mean_edge_length(disk), e, 0.15 * e);
  EXPECT_GT(min_angle(disk), 40.0 * std::numbers::pi / 180.0);
}

TEST(Shapes, PlaneGridCoversTheSquare) {
  const TriMesh grid = test::make_plane_grid(0.02, 0.001);
  EXPECT_TRUE(report(grid).is_clean_face_mesh()) << report(grid).summary();
  EXPECT_EQ(grid.num_vertices(), 41u * 41u);
  EXPECT_EQ(grid.num_faces(), 2u * 40u * 40u);
  EXPECT_NEAR(total_area(grid), 0.04 * 0.04, 1e-15);
  for (const Face& f : grid.faces) ASSERT_GT(face_normal(grid, f).z(), 0.0);
  EXPECT_NEAR(max_edge_length(grid), 0.001 * std::sqrt(2.0), 1e-12);
}

TEST(Shapes, IcosphereIsClosedOutwardAndOnTheSphere) {
  const double r = 0.1;
  for (int s = 0; s <= 4; ++s) {
    const TriMesh sphere = test::make_icosphere(r, s);
    const std::size_t n2 = std::size_t{1} << (2 * s);  // frequency^2
    EXPECT_EQ(sphere.num_vertices(), 10 * n2 + 2);
    EXPECT_EQ(sphere.num_faces(), 20 * n2);
    const MeshReport rep = report(sphere);
    EXPECT_TRUE(rep.is_manifold() && rep.inconsistent_orientation_edges == 0 && rep.duplicate_vertices == 0 &&
                rep.degenerate_faces == 0 && rep.boundary_loops == 0 && rep.components == 1)
        << rep.summary();
    expect_on_sphere(sphere, r);
    const double factor = inscribed_area_factor(r, max_edge_length(sphere));
    EXPECT_LT(total_area(sphere), 4.0 * std::numbers::pi * r * r);
    EXPECT_GT(total_area(sphere), 4.0 * std::numbers::pi * r * r * factor);
    EXPECT_LT(signed_volume(sphere), 4.0 / 3.0 * std::numbers::pi * r * r * r);
    EXPECT_GT(signed_volume(sphere), 4.0 / 3.0 * std::numbers::pi * r * r * r * std::pow(factor, 1.5));
  }
}

TEST(Shapes, GeodesicSphereAnyFrequency) {
  const TriMesh sphere = test::make_geodesic_sphere(1.0, 7);
  EXPECT_EQ(sphere.num_vertices(), 10u * 49u + 2u);
  EXPECT_EQ(report(sphere).boundary_loops, 0);
  EXPECT_EQ(report(sphere).inconsistent_orientation_edges, 0);
  EXPECT_GT(signed_volume(sphere), 0.0);
  EXPECT_GT(min_angle(sphere), 45.0 * std::numbers::pi / 180.0);
}

TEST(Shapes, SphereWithMillimetreEdges) {
  const double r = 0.1, e = 0.001;
  const TriMesh sphere = test::make_sphere_with_edge(r, e);
  EXPECT_NEAR(mean_edge_length(sphere), e, 0.1 * e);
  expect_on_sphere(sphere, r);
  const double factor = inscribed_area_factor(r, max_edge_length(sphere));
  EXPECT_LT(total_area(sphere), 4.0 * std::numbers::pi * r * r);
  EXPECT_GT(total_area(sphere), 4.0 * std::numbers::pi * r * r * factor);
  EXPECT_GT(signed_volume(sphere), 0.0);
}

TEST(Shapes, OpenCylinderIsTheInscribedPrism) {
  const double r = 0.05, h = 0.08, e = 0.002;
  const TriMesh cyl = test::make_open_cylinder(r, h, e);
  const MeshReport rep = report(cyl);
  EXPECT_TRUE(rep.is_manifold() && rep.boundary_loops == 2 && rep.components == 1 &&
              rep.inconsistent_orientation_edges == 0 && rep.degenerate_faces == 0)
      << rep.summary();
  // Consecutive rings are offset by half a step, so every face has its base (a chord c) on one
  // ring and its apex half-way round on the next: height sqrt(dy^2 + sagitta^2).
  const double n = std::round(2.0 * std::numbers::pi * r / e);
  const double chord = 2.0 * r * std::sin(std::numbers::pi / n), sagitta = r * (1.0 - std::cos(std::numbers::pi / n));
  const double bands = std::round(h / (chord * std::sqrt(3.0) / 2.0)), dy = h / bands;
  EXPECT_NEAR(total_area(cyl), n * chord * bands * std::hypot(dy, sagitta), 1e-12);
  EXPECT_GT(total_area(cyl), n * chord * h);  // more than the inscribed prism
  for (const Face& f : cyl.faces) {
    const Vec3 c = centroid(cyl, f);
    ASSERT_GT(face_normal(cyl, f).dot(Vec3(c.x(), 0.0, c.z())), 0.0);  // outwards
  }
  for (const Vec3& v : cyl.vertices) ASSERT_NEAR(std::hypot(v.x(), v.z()), r, 1e-15);
  EXPECT_NEAR(mean_edge_length(cyl), e, 0.1 * e);
  EXPECT_GT(min_angle(cyl), 50.0 * std::numbers::pi / 180.0);
}

TEST(Shapes, SphereCapHasOneBoundaryAtTheCapAngle) {
  const double r = 0.1, cap = 1.2, e = 0.002;
  const TriMesh mesh = test::make_sphere_cap(r, cap, e);
  EXPECT_TRUE(report(mesh).is_clean_face_mesh()) << report(mesh).summary();
  expect_on_sphere(mesh, r);
  const double factor = inscribed_area_factor(r, max_edge_length(mesh));
  const double cap_area = 2.0 * std::numbers::pi * r * r * (1.0 - std::cos(cap));
  EXPECT_LT(total_area(mesh), cap_area);
  // The boundary chords project to great-circle arcs that cut off slivers along the boundary
  // circle (geodesic curvature |cot cap| / r): at most perimeter x curvature x e^2 / 12.
  const double e_max = max_edge_length(mesh);
  const double slivers = 2.0 * std::numbers::pi * r * std::sin(cap) * std::abs(1.0 / std::tan(cap)) / r * e_max * e_max / 12.0;
  EXPECT_GT(total_area(mesh), cap_area * factor - 2.0 * slivers);
  const MeshTopology topo(mesh);
  for (VertexId v : topo.boundary_loops()[0]) {
    ASSERT_NEAR(std::acos(mesh.vertices[ix(v)].z() / r), cap, 1e-9);
  }
  for (const Face& f : mesh.faces) ASSERT_GT(face_normal(mesh, f).dot(centroid(mesh, f)), 0.0);
  EXPECT_NEAR(mean_edge_length(mesh), e, 0.15 * e);
  EXPECT_GT(min_angle(mesh), 35.0 * std::numbers::pi / 180.0);
}

TEST(Shapes, JitterIsTangentialAndDeterministic) {
  const double e = 0.002;
  const TriMesh flat = test::make_plane_disk(0.03, e);
  TriMesh a = flat, b = flat, c = flat;
  test::jitter_vertices(a, 0.25 * e, 7);
  test::jitter_vertices(b, 0.25 * e, 7);
  test::jitter_vertices(c, 0.25 * e, 8);
  EXPECT_EQ(a.vertices, b.vertices);
  EXPECT_NE(a.vertices, c.vertices);
  double moved = 0.0;
  for (std::size_t v = 0; v < a.vertices.size(); ++v) {
    ASSERT_EQ(a.vertices[v].z(), 0.0);  // stays in the plane
    ASSERT_LE((a.vertices[v] - flat.vertices[v]).norm(), 0.25 * e * std::sqrt(2.0) + 1e-15);
    moved = std::max(moved, (a.vertices[v] - flat.vertices[v]).norm());
  }
  EXPECT_GT(moved, 0.1 * e);
  EXPECT_TRUE(report(a).is_clean_face_mesh());
  for (const Face& f : a.faces) ASSERT_GT(face_normal(a, f).z(), 0.0);  // nothing flipped
}

// ---------------------------------------------------------------- simple head

// The default head is built once for the whole suite (it is the expensive part).
const sim::SimpleHead& head() {
  static const sim::SimpleHead built = sim::make_simple_head();
  return built;
}

double ipd() { return (head().landmarks.left_eye - head().landmarks.right_eye).norm(); }

double min_boundary_distance(const TriMesh& mesh, const Vec3& p) {
  const MeshTopology topo(mesh);
  double d = 1e30;
  for (const auto& loop : topo.boundary_loops()) {
    for (VertexId v : loop) d = std::min(d, (mesh.vertices[ix(v)] - p).norm());
  }
  return d;
}

TEST(SimpleHead, DefaultSizeIsAboutSixtyThousandVertices) {
  EXPECT_GE(head().mesh.num_vertices(), 50000u);
  EXPECT_LE(head().mesh.num_vertices(), 70000u);
}

TEST(SimpleHead, IsACleanFaceMesh) {
  const MeshReport rep = report(head().mesh);
  EXPECT_TRUE(rep.is_clean_face_mesh()) << rep.summary();
  EXPECT_EQ(rep.boundary_loops, 1);
  EXPECT_EQ(rep.components, 1);
}

// Every face faces away from the head centre: orientation is outward and the surface never
// folds back over itself (which check_mesh cannot see).
TEST(SimpleHead, FacesPointAwayFromTheCentre) {
  const Vec3 centre(0.0, -0.005, 0.0);
  for (const Face& f : head().mesh.faces) {
    ASSERT_GT(face_normal(head().mesh, f).dot(centroid(head().mesh, f) - centre), 0.0);
  }
  EXPECT_GT(min_angle(head().mesh), 15.0 * std::numbers::pi / 180.0);
}

TEST(SimpleHead, FaceEdgesAreAboutOneAndAHalfMillimetres) {
  double sum = 0.0;
  int count = 0;
  for (const Face& f : head().mesh.faces) {
    const Vec3 c = centroid(head().mesh, f);
    // In front of the ears, forehead to chin.
    if (c.z() < 0.03 || std::abs(c.x()) > 0.06 || c.y() < -0.105 || c.y() > 0.08) continue;
    for (std::size_t k = 0; k < 3; ++k) {
      sum += (head().mesh.vertices[ix(f[k])] - head().mesh.vertices[ix(f[(k + 1) % 3])]).norm();
      ++count;
    }
  }
  ASSERT_GT(count, 0);
  EXPECT_GT(sum / count, 0.0010);
  EXPECT_LT(sum / count, 0.0015);
}

TEST(SimpleHead, LandmarksAreWhereTheyBelong) {
  const FaceLandmarks& lm = head().landmarks;
  EXPECT_GT(ipd(), 0.055);
  EXPECT_LT(ipd(), 0.070);
  EXPECT_GT(lm.left_eye.x(), 0.0);  // the subject's left is +x
  EXPECT_LT(lm.right_eye.x(), 0.0);
  EXPECT_NEAR(lm.left_eye.y(), lm.right_eye.y(), 1e-12);
  EXPECT_GT(lm.nose_tip.z(), lm.left_eye.z() + 0.02);  // the nose sticks out
  EXPECT_LT(lm.nose_tip.y(), lm.left_eye.y());
  EXPECT_GT(lm.nose_tip.y(), lm.chin.y());
  const double chin_drop = lm.left_eye.y() - lm.chin.y();
  EXPECT_GT(chin_drop, 0.08);  // pogonion of an adult: about 95 mm below the eyes
  EXPECT_LT(chin_drop, 0.11);
  EXPECT_NEAR(lm.nose_tip.x(), 0.0, 1e-12);
  EXPECT_NEAR(lm.chin.x(), 0.0, 1e-12);
}

TEST(SimpleHead, LandmarksLieOnTheSurface) {
  const FaceLandmarks& lm = head().landmarks;
  for (const Vec3& p : {lm.left_eye, lm.right_eye, lm.nose_tip, lm.chin}) {
    EXPECT_LT(closest_point_on_mesh(head().mesh, p).distance, 1e-4);
  }
}

TEST(SimpleHead, NoseTipIsTheMostAnteriorVertex) {
  const auto& v = head().mesh.vertices;
  const auto front = std::max_element(v.begin(), v.end(), [](const Vec3& a, const Vec3& b) { return a.z() < b.z(); });
  EXPECT_LT((*front - head().landmarks.nose_tip).norm(), 0.001);
}

// The chin landmark is the most anterior point of the chin bump: higher and lower along the
// front midline the surface lies further back.
TEST(SimpleHead, ChinIsALocalMaximumOfDepth) {
  const FaceLandmarks& lm = head().landmarks;
  double above = -1.0, below = -1.0;
  for (const Vec3& v : head().mesh.vertices) {
    if (std::abs(v.x()) > 1e-12 || v.z() < 0.0) continue;  // front midline only
    if (std::abs(v.y() - (lm.chin.y() + 0.008)) < 0.002) above = std::max(above, v.z());
    if (std::abs(v.y() - (lm.chin.y() - 0.008)) < 0.002) below = std::max(below, v.z());
  }
  EXPECT_LT(above, lm.chin.z());
  EXPECT_LT(below, lm.chin.z());
}

// The paper's spheres (Morpho_E 1.5, Morpho_G 1.65 around the nose tip; AB 1.6 around nose
// tip and chin, times D_eye) must not reach the neck cut.
TEST(SimpleHead, BoundaryIsFarFromNoseAndChin) {
  EXPECT_GT(min_boundary_distance(head().mesh, head().landmarks.nose_tip), 1.7 * ipd());
  EXPECT_GT(min_boundary_distance(head().mesh, head().landmarks.chin), 1.7 * ipd());
}

TEST(SimpleHead, IsDeterministic) {
  const sim::SimpleHead again = sim::make_simple_head();
  EXPECT_EQ(again.mesh.vertices, head().mesh.vertices);
  EXPECT_EQ(again.mesh.faces, head().mesh.faces);
  EXPECT_EQ(again.landmarks.nose_tip, head().landmarks.nose_tip);
}

TEST(SimpleHead, ScaleScalesEverything) {
  sim::SimpleHeadParams p;
  p.scale = 1.1;
  const sim::SimpleHead big = sim::make_simple_head(p);
  const double big_ipd = (big.landmarks.left_eye - big.landmarks.right_eye).norm();
  EXPECT_NEAR(big_ipd, 1.1 * ipd(), 1e-12);
  EXPECT_NEAR((big.landmarks.chin - 1.1 * head().landmarks.chin).norm(), 0.0, 1e-12);
  EXPECT_NEAR(total_area(big.mesh), 1.21 * total_area(head().mesh), 1e-9);
}

TEST(SimpleHead, FatGrowsTheSurfaceButNotTheNose) {
  sim::SimpleHeadParams p;
  p.fat = 1.0;
  const sim::SimpleHead fat = sim::make_simple_head(p);
  EXPECT_TRUE(report(fat.mesh).is_clean_face_mesh()) << report(fat.mesh).summary();
  EXPECT_GT(total_area(fat.mesh), 1.02 * total_area(head().mesh));
  EXPECT_LT((fat.landmarks.nose_tip - head().landmarks.nose_tip).norm(), 0.001);
  EXPECT_LT((fat.landmarks.left_eye - head().landmarks.left_eye).norm(), 0.001);
  for (const Vec3& q : {fat.landmarks.left_eye, fat.landmarks.right_eye, fat.landmarks.nose_tip, fat.landmarks.chin}) {
    EXPECT_LT(closest_point_on_mesh(fat.mesh, q).distance, 1e-4);
  }
  // The neck gets thicker: compare the extent at the height of the cut (x of the widest vertex).
  const auto widest = [](const TriMesh& m) {
    double w = 0.0;
    for (const Vec3& v : m.vertices) {
      if (v.y() < -0.18) w = std::max(w, v.x());
    }
    return w;
  };
  EXPECT_GT(widest(fat.mesh), widest(head().mesh) + 0.005);
  EXPECT_GT(min_boundary_distance(fat.mesh, fat.landmarks.chin), 1.7 * ipd());
}

}  // namespace
}  // namespace fm
