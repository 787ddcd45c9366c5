#include "algo/features/face_measurements.h"

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

#include <Eigen/LU>
#include <gtest/gtest.h>

#include "algo/features/sphere_section.h"
#include "algo/mesh/mesh_topology.h"
#include "sim/simple_head.h"
#include "tests/support/shapes.h"

namespace fm {
namespace {


// Landmarks placed on a sphere of radius R centred at the origin, "face" towards +z.
FaceLandmarks sphere_landmarks(double R) {
  FaceLandmarks lm;
  lm.left_eye = R * Vec3(0.3, 0.35, 1).normalized();
  lm.right_eye = R * Vec3(-0.3, 0.35, 1).normalized();
  lm.nose_tip = Vec3(0, 0, R);
  lm.chin = R * Vec3(0, -0.6, 1).normalized();
  return lm;
}

// The two points on the sphere |P| = R at distance r1 from N and r2 from C (both on it).
double analytic_ab(double R, const Vec3& N, const Vec3& C, double r1, double r2) {
  // P.N = R^2 - r1^2/2 and P.C = R^2 - r2^2/2 fix P's part in span(N, C); |P| = R the rest.
  Eigen::Matrix2d G;
  G << N.dot(N), N.dot(C), C.dot(N), C.dot(C);
  const Eigen::Vector2d ab = G.lu().solve(Eigen::Vector2d(R * R - r1 * r1 / 2, R * R - r2 * r2 / 2));
  const Vec3 in_plane = ab[0] * N + ab[1] * C;
  const double off = std::sqrt(R * R - in_plane.squaredNorm());
  const Vec3 P1 = in_plane + off * N.cross(C).normalized();
  const Vec3 P2 = in_plane - off * N.cross(C).normalized();
  return R * std::acos(P1.dot(P2) / (R * R));
}

struct SphereCase {
  double R = 0.1;
  TriMesh mesh;
  FaceLandmarks lm;
};

const SphereCase& sphere_case() {
  static const SphereCase c = [] {
    SphereCase s;
    s.mesh = test::make_sphere_with_edge(s.R, 0.001);
    s.lm = sphere_landmarks(s.R);
    return s;
  }();
  return c;
}

TEST(FaceMeasurements, SphereMatchesAnalyticValues) {
  const SphereCase& s = sphere_case();
  FaceMeasurer measurer(s.mesh);
  MeasurementParams p;
  auto r = measurer.measure(s.lm, p);
  ASSERT_TRUE(r.ok()) << r.error().message;
  const FaceMeasurements& m = *r;
  const double R = s.R, D = m.d_eye_m;
  EXPECT_LT(m.landmarks.snap_distance_m[0], 1e-5);  // landmarks are on the sphere, so on the mesh
  EXPECT_NEAR(D, (s.lm.left_eye - s.lm.right_eye).norm(), 1e-5);
  // Morpho_E: sections 2 pi r sqrt(1 - r^2/4R^2) grow up to r = sqrt(2) R > R_E: max at R_E.
  const double re = 1.5 * D;
  const double morpho_e = 2 * std::numbers::pi * re * std::sqrt(1 - re * re / (4 * R * R));
  EXPECT_NEAR(m.morpho_e_m, morpho_e, 1e-3 * morpho_e);
  EXPECT_EQ(m.morpho_e_curve_m.size(), 20u);
  // Morpho_G: geodesic circles 2 pi R sin(rho/R) grow up to rho = pi R / 2 > R_G: max at R_G.
  const double rg = 1.65 * D;
  const double morpho_g = 2 * std::numbers::pi * R * std::sin(rg / R);
  EXPECT_NEAR(m.morpho_g_m, morpho_g, 0.005 * morpho_g);
  // Annuli: by Archimedes the area within distance r of a point of the sphere is pi r^2.
  const double annuli = std::numbers::pi * (std::pow(1.55 * D, 2) - std::pow(1.4 * D, 2));
  EXPECT_NEAR(m.annuli_m2, annuli, 2e-3 * annuli);
  // AB: great-circle arc between the two points where the spheres meet.
  const double ab = analytic_ab(R, m.landmarks.on_surface.nose_tip, m.landmarks.on_surface.chin, p.lambda_nose * D,
                                p.lambda_chin * D);
  EXPECT_EQ(m.ab.lambda_nose, p.lambda_nose);  // the parameters are kept with the measurement
  EXPECT_EQ(m.ab.lambda_chin, p.lambda_chin);
  EXPECT_NEAR(m.ab.length_m, ab, 0.005 * ab);
  EXPECT_GT(m.ab.points[0].x(), 0.0);  // the subject's left is +x
  EXPECT_LT(m.ab.points[1].x(), 0.0);
  std::printf("sphere R=100 mm: morpho_e %+.3f%% morpho_g %+.3f%% annuli %+.3f%% ab %+.3f%%\n",
              100 * (m.morpho_e_m / morpho_e - 1), 100 * (m.morpho_g_m / morpho_g - 1),
              100 * (m.annuli_m2 / annuli - 1), 100 * (m.ab.length_m / ab - 1));
}

// A measurer given the mesh's topology (as the scan hands over the trim's) measures the same, bit
// for bit, as one that builds it.
TEST(FaceMeasurements, AHandedOverTopologyGivesTheSameMeasurements) {
  const SphereCase& s = sphere_case();
  MeasurementParams p;
  FaceMeasurer built(s.mesh);
  FaceMeasurer given(s.mesh, MeshTopology(s.mesh));
  auto a = built.measure(s.lm, p);
  auto b = given.measure(s.lm, p);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->d_eye_m, b->d_eye_m);
  EXPECT_EQ(a->morpho_e_m, b->morpho_e_m);
  EXPECT_EQ(a->morpho_g_m, b->morpho_g_m);
  EXPECT_EQ(a->morpho_e_curve_m, b->morpho_e_curve_m);
  EXPECT_EQ(a->morpho_g_curve_m, b->morpho_g_curve_m);
  EXPECT_EQ(a->annuli_m2, b->annuli_m2);
  EXPECT_EQ(a->ab.length_m, b->ab.length_m);
}

TEST(FaceMeasurements, DijkstraOverestimatesGeodesicMeasures) {
  const SphereCase& s = sphere_case();
  FaceMeasurer measurer(s.mesh);
  MeasurementParams p;
  auto exact = measurer.measure(s.lm, p);
  p.geodesic = GeodesicMethod::kDijkstra;
  auto dijkstra = measurer.measure(s.lm, p);
  ASSERT_TRUE(exact.ok() && dijkstra.ok());
  std::printf("dijkstra vs exact on the sphere: morpho_g %+.2f%%, ab %+.2f%%\n",
              100 * (dijkstra->morpho_g_m / exact->morpho_g_m - 1), 100 * (dijkstra->ab.length_m / exact->ab.length_m - 1));
  EXPECT_GT(dijkstra->ab.length_m, exact->ab.length_m);
  EXPECT_LT(dijkstra->morpho_g_m, exact->morpho_g_m);  // longer distances: a smaller disk at R_G
  EXPECT_EQ(dijkstra->morpho_e_m, exact->morpho_e_m);    // Euclidean measures do not change
}

TEST(FaceMeasurements, ConvergesAsTheMeshIsRefined) {
  const double R = 0.1;
  const FaceLandmarks lm = sphere_landmarks(R);
  double previous = 1.0;
  for (const double h : {0.004, 0.002, 0.001}) {
    const TriMesh mesh = test::make_sphere_with_edge(R, h);
    FaceMeasurer measurer(mesh);
    MeasurementParams p;
    p.max_snap_m = 0.01;
    auto r = measurer.measure(lm, p);
    ASSERT_TRUE(r.ok()) << r.error().message;
    const double D = r->d_eye_m;
    const double truth = 2 * std::numbers::pi * R * std::sin(1.65 * D / R);
    const double err = std::abs(r->morpho_g_m / truth - 1);
    std::printf("edge %.0f mm: morpho_g relative error %.4f%%\n", h * 1e3, 100 * err);
    EXPECT_LT(err, previous);
    previous = err;
  }
}

struct Motion {
  Eigen::Matrix3d R;
  Vec3 t;
};

Motion random_motion(unsigned seed, double scale) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Eigen::Quaterniond q = Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized();
  return {scale * q.toRotationMatrix(), Vec3(u(rng), u(rng), u(rng))};
}

FaceLandmarks moved(const FaceLandmarks& lm, const Motion& m) {
  return {m.R * lm.left_eye + m.t, m.R * lm.right_eye + m.t, m.R * lm.nose_tip + m.t, m.R * lm.chin + m.t};
}

TEST(FaceMeasurements, InvariantUnderRigidMotionAndScaling) {
  const sim::SimpleHead head = sim::make_simple_head();
  MeasurementParams p;
  FaceMeasurer base_measurer(head.mesh);
  auto base = base_measurer.measure(head.landmarks, p);
  ASSERT_TRUE(base.ok()) << base.error().message;
  const unsigned seed = 20261213u;
  for (const double scale : {1.0, 1.37}) {
    const Motion motion = random_motion(seed, scale);
    TriMesh mesh = head.mesh;
    transform_mesh(mesh, motion.R, motion.t);
    FaceMeasurer measurer(mesh);
    auto r = measurer.measure(moved(head.landmarks, motion), p);
    ASSERT_TRUE(r.ok()) << r.error().message;
    SCOPED_TRACE("seed " + std::to_string(seed) + " scale " + std::to_string(scale));
    EXPECT_NEAR(r->morpho_e(), base->morpho_e(), 1e-9 * base->morpho_e());
    EXPECT_NEAR(r->morpho_g(), base->morpho_g(), 1e-9 * base->morpho_g());
    EXPECT_NEAR(r->annuli(), base->annuli(), 1e-9 * base->annuli());
    EXPECT_NEAR(r->ab_normalised(), base->ab_normalised(), 1e-9 * base->ab_normalised());
    if (scale == 1.0) {
      EXPECT_NEAR(r->morpho_e_m, base->morpho_e_m, 1e-9 * base->morpho_e_m);
    }
  }
}

TEST(FaceMeasurements, SimpleHeadAbPathRunsUnderTheChin) {
  const sim::SimpleHead head = sim::make_simple_head();
  FaceMeasurer measurer(head.mesh);
  MeasurementParams p;  // the default: the paper's Figure 6 caption, AB_{1.7,1.4}
  EXPECT_EQ(p.lambda_nose, 1.7);
  EXPECT_EQ(p.lambda_chin, 1.4);
  auto r = measurer.measure(head.landmarks, p);
  ASSERT_TRUE(r.ok()) << r.error().message;
  std::printf("simple head: D_eye %.1f mm, morpho_e %.1f mm, morpho_g %.1f mm, annuli %.0f mm2, ab %.1f mm, "
              "ab path lowest %.1f mm below the chin\n",
              r->d_eye_m * 1e3, r->morpho_e_m * 1e3, r->morpho_g_m * 1e3, r->annuli_m2 * 1e6, r->ab.length_m * 1e3,
              r->ab.path_lowest_below_chin_m * 1e3);
  EXPECT_GT(r->ab.path_lowest_below_chin_m, 0.0);
  EXPECT_TRUE(r->ab.below_chin);
  // The text's 1.6 / 1.6 on the same head: the points rise to the cheeks and the path crosses
  // the face above the chin, which the flag says.
  p.lambda_nose = p.lambda_chin = 1.6;
  auto t = measurer.measure(head.landmarks, p);
  ASSERT_TRUE(t.ok()) << t.error().message;
  EXPECT_EQ(t->ab.below_chin, t->ab.path_lowest_below_chin_m > 0.0);
  EXPECT_EQ(t->ab.lambda_nose, 1.6);
}

TEST(FaceMeasurements, RefusesWhenTheSphereReachesTheBoundary) {
  const double R = 0.1;
  const TriMesh cap = test::make_sphere_cap(R, 0.8, 0.002);  // boundary 0.8 rad = 78 mm from the pole
  FaceMeasurer measurer(cap);
  auto r = measurer.measure(sphere_landmarks(R), MeasurementParams{});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kBoundaryTooClose);
  EXPECT_NE(r.error().message.find("morpho_e"), std::string::npos) << r.error().message;
  EXPECT_NE(r.error().message.find("falls short by"), std::string::npos) << r.error().message;
  // A single measurement with a smaller reach still works on the same mesh.
  auto snapped = snap_landmarks(cap, sphere_landmarks(R), 0.005);
  ASSERT_TRUE(snapped.ok());
  MeasurementParams small;
  small.k_g = 0.5;
  std::vector<double> curve;
  EXPECT_TRUE(measurer.morpho_g(*snapped, small, curve).ok());
  small.k_g = 1.65;
  auto g = measurer.morpho_g(*snapped, small, curve);
  ASSERT_FALSE(g.ok());
  EXPECT_NE(g.error().message.find("morpho_g"), std::string::npos);
}

// The faces of m whose centroid satisfies keep, with the vertices they use.
template <class Keep>
TriMesh keep_faces(const TriMesh& m, Keep keep) {
  TriMesh out;
  std::vector<VertexId> map(m.vertices.size(), -1);
  for (const Face& f : m.faces) {
    const Vec3 c = (m.vertices[static_cast<std::size_t>(f[0])] + m.vertices[static_cast<std::size_t>(f[1])] +
                    m.vertices[static_cast<std::size_t>(f[2])]) / 3.0;
    if (!keep(c)) continue;
    Face g;
    for (std::size_t k = 0; k < 3; ++k) {
      VertexId& id = map[static_cast<std::size_t>(f[k])];
      if (id < 0) {
        id = static_cast<VertexId>(out.vertices.size());
        out.vertices.push_back(m.vertices[static_cast<std::size_t>(f[k])]);
      }
      g[k] = id;
    }
    out.faces.push_back(g);
  }
  return out;
}

// AB takes the lowest meeting points of its spheres: a scan that ends within lambda_nose D_eye
// of the nose tip above it (the forehead's top on a large head) still measures it, the same as
// the whole head; one that ends there below the nose tip is refused.
TEST(FaceMeasurements, AbNeedsTheNoseSphereClosedOnlyBelowTheNoseTip) {
  const SphereCase& s = sphere_case();
  const double R = s.R;
  FaceMeasurer whole(s.mesh);
  auto snapped = snap_landmarks(s.mesh, s.lm, 0.005);
  ASSERT_TRUE(snapped.ok());
  MeasurementParams p;
  auto full = whole.ab(*snapped, p);
  ASSERT_TRUE(full.ok()) << full.error().message;
  const double r1 = p.lambda_nose * (snapped->on_surface.left_eye - snapped->on_surface.right_eye).norm();

  // Cut 40 mm above the nose tip (the eyes are 32 mm above it): 41 mm from the nose tip < r1.
  const TriMesh top_cut = keep_faces(s.mesh, [](const Vec3& c) { return c.y() < 0.04; });
  ASSERT_LT(distance_to_boundary(top_cut, MeshTopology(top_cut), s.lm.nose_tip), r1);
  FaceMeasurer cut(top_cut);
  auto a = cut.ab(*snapped, p);
  ASSERT_TRUE(a.ok()) << a.error().message;
  EXPECT_TRUE(a->below_chin);
  // The same two points, and the path under the chin is the same surface's.
  EXPECT_LT((a->points[0] - full->points[0]).norm(), 1e-9);
  EXPECT_LT((a->points[1] - full->points[1]).norm(), 1e-9);
  EXPECT_NEAR(a->length_m, full->length_m, 1e-3 * full->length_m);

  // Cut on the subject's left below the nose tip's height, 52 mm from it: refused.
  const TriMesh side_cut = keep_faces(s.mesh, [R](const Vec3& c) { return !(c.x() > 0.5 * R && c.y() < 0.0); });
  FaceMeasurer side(side_cut);
  auto b = side.ab(*snapped, p);
  ASSERT_FALSE(b.ok());
  EXPECT_EQ(b.error().code, ErrorCode::kBoundaryTooClose);
  EXPECT_NE(b.error().message.find("ab: the lower half of the sphere"), std::string::npos) << b.error().message;
}

TEST(FaceMeasurements, LandmarksOffTheSurface) {
  const SphereCase& s = sphere_case();
  FaceLandmarks lm = s.lm;
  lm.chin *= 1.02;  // 2 mm outside: snapped and reported
  auto ok = snap_landmarks(s.mesh, lm, 0.005);
  ASSERT_TRUE(ok.ok());
  EXPECT_NEAR(ok->snap_distance_m[3], 0.002, 1e-4);
  lm.nose_tip *= 0.9;  // 10 mm inside the head: refused
  auto bad = snap_landmarks(s.mesh, lm, 0.005);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("nose_tip"), std::string::npos);
}

TEST(FaceMeasurements, AbWithoutCandidatesIsAClearError) {
  const SphereCase& s = sphere_case();
  FaceMeasurer measurer(s.mesh);
  MeasurementParams p;
  p.lambda_chin = 0.2;  // the chin sphere is far too small to meet the nose sphere
  auto r = measurer.measure(s.lm, p);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kNotFound);
  EXPECT_NE(r.error().message.find("ab:"), std::string::npos);
}

}  // namespace
}  // namespace fm
