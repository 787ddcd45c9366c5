// Tests of the anatomical head generator (sim/head_generator.h). Heads are expensive (about
// 0.3 s each optimised, 10-30x more under sanitizers or qemu), so the suite builds a handful of
// them once and shares them between tests.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <span>
#include <string>
#include <vector>

#include "algo/features/face_measurements.h"
#include "algo/mesh/closest_point.h"
#include "algo/mesh/mesh_checks.h"
#include "algo/mesh/mesh_topology.h"
#include "sim/head_generator.h"

namespace fm {
namespace {

constexpr double kPi = std::numbers::pi;

// Four subjects that span the parameter ranges: both sexes, fat 0 and 1, size 0.9 to 1.1.
const std::array<sim::HeadParams, 4> kSubjects = {{
    {sim::Sex::kFemale, 1, 0.0, 1.0},
    {sim::Sex::kMale, 2, 1.0, 1.1},
    {sim::Sex::kFemale, 3, 1.0, 0.9},
    {sim::Sex::kMale, 4, 0.0, 0.9},
}};

const sim::GeneratedHead& subject(std::size_t i) {
  static const std::array<sim::GeneratedHead, 4> heads = [] {
    std::array<sim::GeneratedHead, 4> h;
    for (std::size_t k = 0; k < h.size(); ++k) h[k] = sim::generate_head(kSubjects[k]);
    return h;
  }();
  return heads[i];
}

const std::vector<sim::GeneratedHead>& series() {
  static const std::vector<sim::GeneratedHead> s = sim::fattening_series({sim::Sex::kMale, 11, 0.0, 1.0}, 5);
  return s;
}

std::string describe(const sim::HeadParams& p) {
  return std::string(p.sex == sim::Sex::kMale ? "male" : "female") + " seed " + std::to_string(p.identity_seed) +
         " fat " + std::to_string(p.fat) + " size " + std::to_string(p.size);
}

Vec3 face_normal(const TriMesh& mesh, FaceId f) {
  const Face& t = mesh.faces[ix(f)];
  const Vec3& a = mesh.vertices[ix(t[0])];
  return (mesh.vertices[ix(t[1])] - a).cross(mesh.vertices[ix(t[2])] - a);
}

// Smallest interior angle of any face (radians): catches slivers.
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

// Largest angle between the normals of two faces sharing an edge: a fold shows as ~180 deg.
double max_dihedral(const TriMesh& mesh, const MeshTopology& topo) {
  double largest = 0.0;
  for (const Edge& e : topo.edges()) {
    if (e.f1 < 0) continue;
    const Vec3 a = face_normal(mesh, e.f0).normalized(), b = face_normal(mesh, e.f1).normalized();
    largest = std::max(largest, std::acos(std::clamp(a.dot(b), -1.0, 1.0)));
  }
  return largest;
}

// Volume enclosed by the mesh and its planar bottom cut (the cap adds nothing seen from a
// point in the cut plane): positive iff the faces point outwards.
double signed_volume(const TriMesh& mesh, const Vec3& origin_on_cut) {
  double six_v = 0.0;
  for (const Face& f : mesh.faces) {
    const Vec3 a = mesh.vertices[ix(f[0])] - origin_on_cut, b = mesh.vertices[ix(f[1])] - origin_on_cut,
               c = mesh.vertices[ix(f[2])] - origin_on_cut;
    six_v += a.dot(b.cross(c));
  }
  return six_v / 6.0;
}

// Length of the mesh's section by the horizontal plane at height y (one loop round the neck).
double section_length(const TriMesh& mesh, double y) {
  double length = 0.0;
  for (const Face& f : mesh.faces) {
    std::vector<Vec3> cut;
    for (std::size_t k = 0; k < 3; ++k) {
      const Vec3 &a = mesh.vertices[ix(f[k])], &b = mesh.vertices[ix(f[(k + 1) % 3])];
      if ((a.y() < y) != (b.y() < y)) cut.push_back(a + (y - a.y()) / (b.y() - a.y()) * (b - a));
    }
    if (cut.size() == 2) length += (cut[0] - cut[1]).norm();
  }
  return length;
}

TEST(HeadGenerator, TopologyIsTheSameForEveryone) {
  const TriMesh& a = subject(0).mesh;
  for (std::size_t i = 1; i < kSubjects.size(); ++i) {
    SCOPED_TRACE(describe(kSubjects[i]));
    EXPECT_EQ(subject(i).mesh.num_vertices(), a.num_vertices());
    EXPECT_TRUE(subject(i).mesh.faces == a.faces);
  }
  EXPECT_GE(a.num_vertices(), 60000u);
  EXPECT_LE(a.num_vertices(), 80000u);
}

TEST(HeadGenerator, IsACleanFaceMeshWithoutFoldsOrSlivers) {
  for (std::size_t i = 0; i < kSubjects.size(); ++i) {
    SCOPED_TRACE(describe(kSubjects[i]));
    const TriMesh& mesh = subject(i).mesh;
    const MeshTopology topo(mesh);
    const MeshReport rep = check_mesh(mesh, topo);
    EXPECT_TRUE(rep.is_clean_face_mesh()) << rep.summary();
    ASSERT_EQ(topo.boundary_loops().size(), 1u);
    // The boundary is the horizontal cut.
    const double cut_y = mesh.vertices[ix(topo.boundary_loops()[0][0])].y();
    for (VertexId v : topo.boundary_loops()[0]) ASSERT_NEAR(mesh.vertices[ix(v)].y(), cut_y, 1e-12);
    EXPECT_GT(signed_volume(mesh, Vec3(0.0, cut_y, 0.0)), 0.0);
    EXPECT_LT(max_dihedral(mesh, topo), 60.0 * kPi / 180.0);
    EXPECT_GT(min_angle(mesh), 15.0 * kPi / 180.0);
  }
}

TEST(HeadGenerator, FaceEdgesAreAboutOneAndAQuarterMillimetres) {
  const TriMesh& mesh = subject(0).mesh;
  const FaceLandmarks& lm = subject(0).landmarks;
  double sum = 0.0;
  int count = 0;
  for (const Face& f : mesh.faces) {
    const Vec3 c = (mesh.vertices[ix(f[0])] + mesh.vertices[ix(f[1])] + mesh.vertices[ix(f[2])]) / 3.0;
    // In front of the ears, forehead to chin.
    if (c.z() < 0.03 || std::abs(c.x()) > 0.06 || c.y() < lm.chin.y() - 0.02 || c.y() > lm.left_eye.y() + 0.06) continue;
    for (std::size_t k = 0; k < 3; ++k) {
      sum += (mesh.vertices[ix(f[k])] - mesh.vertices[ix(f[(k + 1) % 3])]).norm();
      ++count;
    }
  }
  ASSERT_GT(count, 0);
  EXPECT_GT(sum / count, 0.0010);
  EXPECT_LT(sum / count, 0.0015);
}

TEST(HeadGenerator, LandmarksLieOnTheSkinWhereTheyBelong) {
  for (std::size_t i = 0; i < kSubjects.size(); ++i) {
    SCOPED_TRACE(describe(kSubjects[i]));
    const sim::GeneratedHead& h = subject(i);
    const FaceLandmarks& lm = h.landmarks;
    for (const Vec3& p : {lm.left_eye, lm.right_eye, lm.nose_tip, lm.chin}) {
      EXPECT_LT(closest_point_on_mesh(h.mesh, p).distance, 1e-4);
    }
    const double ipd = sim::interpupillary_distance(lm);
    const sim::HeadIdentity id = sim::draw_identity(kSubjects[i].sex, kSubjects[i].identity_seed);
    EXPECT_GE(ipd, 0.052);
    EXPECT_LE(ipd, 0.0761);
    // The identity's IPD across, the asymmetry's height difference between the eyes up and down
    // (the asymmetry displacement of each eye is its Gaussian's peak, the other eye's tail is
    // exp(-0.5 (IPD / 15 mm)^2) < 1e-3 of it).
    EXPECT_NEAR(ipd, std::hypot(id.ipd_m, id.eye_height_diff_m), 2e-6);
    EXPECT_NEAR(lm.left_eye.y() - lm.right_eye.y(), id.eye_height_diff_m, 2e-6);
    EXPECT_GT(lm.left_eye.x(), 0.0);  // the subject's left is +x
    EXPECT_GT(lm.nose_tip.z(), lm.left_eye.z() + 0.02);
    EXPECT_GT(lm.left_eye.y(), lm.nose_tip.y());
    EXPECT_GT(lm.nose_tip.y(), lm.chin.y());
    const double chin_drop = (lm.left_eye.y() - lm.chin.y()) / kSubjects[i].size;
    EXPECT_GT(chin_drop, 0.075);
    EXPECT_LT(chin_drop, 0.11);
    // The nose tip is the most anterior point of the face near the midline.
    for (const Vec3& v : h.mesh.vertices) {
      if (std::abs(v.x()) < 0.02 && v.y() > lm.chin.y() && v.y() < lm.left_eye.y() + 0.03) {
        ASSERT_LE(v.z(), lm.nose_tip.z() + 1e-12);
      }
    }
  }
}

// The chin landmark is the most anterior point of the chin: the midline lies further back
// both above it (the mentolabial groove) and below it.
TEST(HeadGenerator, ChinIsALocalMaximumOfDepth) {
  const sim::GeneratedHead& h = subject(1);
  const FaceLandmarks& lm = h.landmarks;
  double above = -1.0, below = -1.0;
  for (const Vec3& v : h.mesh.vertices) {
    if (v.x() != 0.0 || v.z() < 0.0) continue;  // front midline only
    if (std::abs(v.y() - (lm.chin.y() + 0.008)) < 0.002) above = std::max(above, v.z());
    if (std::abs(v.y() - (lm.chin.y() - 0.008)) < 0.002) below = std::max(below, v.z());
  }
  EXPECT_LT(above, lm.chin.z());
  EXPECT_LT(below, lm.chin.z());
}

// Vertex regions (the ground truth of segmentation): one per vertex, each region one
// connected piece, and the anatomical points where they belong on every subject.
TEST(HeadGenerator, VertexRegionsAreContiguousAndPlausible) {
  using sim::PixelLabel;
  const std::span<const PixelLabel> region = sim::template_vertex_regions();
  const TriMesh& mesh = subject(0).mesh;
  ASSERT_EQ(region.size(), mesh.num_vertices());
  const MeshTopology topo(mesh);
  // Union-find over the edges joining two vertices of the same region.
  std::vector<std::size_t> parent(mesh.num_vertices());
  for (std::size_t v = 0; v < parent.size(); ++v) parent[v] = v;
  const auto root = [&](std::size_t v) {
    while (parent[v] != v) v = parent[v] = parent[parent[v]];
    return v;
  };
  for (const Edge& e : topo.edges()) {
    if (region[ix(e.v0)] == region[ix(e.v1)]) parent[root(ix(e.v0))] = root(ix(e.v1));
  }
  std::array<int, sim::kNumPixelLabels> count{}, pieces{};
  for (std::size_t v = 0; v < parent.size(); ++v) {
    ++count[static_cast<std::size_t>(region[v])];
    if (root(v) == v) ++pieces[static_cast<std::size_t>(region[v])];
  }
  for (const PixelLabel l : {PixelLabel::kFace, PixelLabel::kNeck, PixelLabel::kHair, PixelLabel::kTorso}) {
    const auto k = static_cast<std::size_t>(l);
    std::printf("region %d: %d vertices, %d piece(s)\n", static_cast<int>(k), count[k], pieces[k]);
    EXPECT_GT(count[k], 500);
    EXPECT_EQ(pieces[k], 1);
  }
  EXPECT_EQ(count[static_cast<std::size_t>(PixelLabel::kBackground)] + count[static_cast<std::size_t>(PixelLabel::kOther)], 0);
  EXPECT_EQ(region[0], PixelLabel::kHair);  // the crown
  for (const VertexId v : topo.boundary_loops().at(0)) EXPECT_EQ(region[ix(v)], PixelLabel::kTorso);
  for (std::size_t i = 0; i < kSubjects.size(); ++i) {
    SCOPED_TRACE(describe(kSubjects[i]));
    const sim::GeneratedHead& h = subject(i);
    const auto nearest = [&](const Vec3& p) {
      std::size_t best = 0;
      for (std::size_t v = 1; v < h.mesh.num_vertices(); ++v) {
        if ((h.mesh.vertices[v] - p).squaredNorm() < (h.mesh.vertices[best] - p).squaredNorm()) best = v;
      }
      return region[best];
    };
    const FaceLandmarks& lm = h.landmarks;
    for (const Vec3& p : {lm.nose_tip, lm.left_eye, lm.right_eye, lm.chin}) EXPECT_EQ(nearest(p), PixelLabel::kFace);
    EXPECT_EQ(nearest(lm.nose_tip + Vec3(0.0, 0.04, 0.0)), PixelLabel::kFace);  // the forehead
    int front_neck = 0;
    for (std::size_t v = 0; v < h.mesh.num_vertices(); ++v) {
      const Vec3& p = h.mesh.vertices[v];
      if (std::abs(p.x()) < 0.003 && p.z() > 0.0 && std::abs(p.y() - (lm.chin.y() - 0.05)) < 0.002) {
        EXPECT_EQ(region[v], PixelLabel::kNeck);
        ++front_neck;
      }
    }
    EXPECT_GT(front_neck, 0);
  }
}

TEST(HeadGenerator, IsDeterministic) {
  const sim::GeneratedHead again = sim::generate_head(kSubjects[0]);
  EXPECT_TRUE(again.mesh.vertices == subject(0).mesh.vertices);
  EXPECT_EQ(again.landmarks.nose_tip, subject(0).landmarks.nose_tip);
  EXPECT_EQ(again.landmarks.chin, subject(0).landmarks.chin);
}

TEST(HeadGenerator, IdentitySeedChangesTheFace) {
  const sim::HeadIdentity a = sim::draw_identity(sim::Sex::kFemale, 1), b = sim::draw_identity(sim::Sex::kFemale, 3);
  EXPECT_NE(a.ipd_m, b.ipd_m);
  EXPECT_NE(a.nose_projection, b.nose_projection);
  // Subjects 0 and 2 are both female: their faces differ beyond size.
  const FaceLandmarks &p = subject(0).landmarks, &q = subject(2).landmarks;
  const double proj_p = (p.nose_tip.z() - p.left_eye.z()) / sim::interpupillary_distance(p);
  const double proj_q = (q.nose_tip.z() - q.left_eye.z()) / sim::interpupillary_distance(q);
  EXPECT_GT(std::abs(proj_p - proj_q), 0.005);
  EXPECT_GT(std::abs(sim::interpupillary_distance(p) - sim::interpupillary_distance(q)), 1e-4);
}

// Many identities without building meshes: the IPD stays in the adult range and the sexes
// differ in the mean as specified (female 61.7 mm, male 64 mm).
TEST(HeadGenerator, IdentityStatistics) {
  double sum_f = 0.0, sum_m = 0.0;
  constexpr int kN = 2000;
  for (std::uint32_t seed = 0; seed < kN; ++seed) {
    const sim::HeadIdentity f = sim::draw_identity(sim::Sex::kFemale, seed);
    const sim::HeadIdentity m = sim::draw_identity(sim::Sex::kMale, seed);
    ASSERT_GE(f.ipd_m, 0.052);
    ASSERT_LE(m.ipd_m, 0.076);
    sum_f += f.ipd_m;
    sum_m += m.ipd_m;
    ASSERT_GT(m.stature, 0.9);
    ASSERT_LT(f.stature, 1.1);
  }
  EXPECT_NEAR(sum_f / kN, 0.0617, 0.0005);
  EXPECT_NEAR(sum_m / kN, 0.0640, 0.0005);
}

TEST(HeadGenerator, MeasurementsStayClearOfTheBoundary) {
  for (std::size_t i = 0; i < kSubjects.size(); ++i) {
    SCOPED_TRACE(describe(kSubjects[i]));
    FaceMeasurer measurer(subject(i).mesh);
    const auto r = measurer.measure(subject(i).landmarks, MeasurementParams{});
    ASSERT_TRUE(r.ok()) << r.error().message;
    EXPECT_GT(r->morpho_e(), 4.0);
    EXPECT_LT(r->morpho_e(), 10.0);
  }
}

// The paper's Figure 5 pattern: fat grows the face periphery and the neck, so every
// measurement grows with it, while the nose tip stays put.
TEST(HeadGenerator, FatteningSeriesGrowsEveryMeasurement) {
  const std::vector<sim::GeneratedHead>& s = series();
  ASSERT_EQ(s.size(), 5u);  // fat 0, 0.25, ..., 1: five heads keep the suite short under qemu
  std::array<double, 4> previous{};
  double previous_neck = 0.0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    SCOPED_TRACE("step " + std::to_string(i));
    FaceMeasurer measurer(s[i].mesh);
    const auto r = measurer.measure(s[i].landmarks, MeasurementParams{});
    ASSERT_TRUE(r.ok()) << r.error().message;
    const std::array<double, 4> now = {r->morpho_e_m, r->morpho_g_m, r->annuli_m2, r->ab.length_m};
    const double neck = section_length(s[i].mesh, s[0].landmarks.chin.y() - 0.05);
    if (i > 0) {
      for (std::size_t k = 0; k < now.size(); ++k) EXPECT_GT(now[k], previous[k]) << "measurement " << k;
      EXPECT_GT(neck, previous_neck);
    }
    EXPECT_LT((s[i].landmarks.nose_tip - s[0].landmarks.nose_tip).norm(), 0.001);
    EXPECT_LT((s[i].landmarks.left_eye - s[0].landmarks.left_eye).norm(), 2e-4);
    // Snapped to the mesh: each eye moves by at most the chord sag over the cornea (1.3 mm edges
    // on its ~10 mm radius of curvature: e^2 / 8R = 2e-5 m), the fat step's own drift aside.
    EXPECT_NEAR(r->d_eye_m, sim::interpupillary_distance(s[0].landmarks), 6e-5);
    previous = now;
    previous_neck = neck;
  }
  EXPECT_GT(previous_neck, section_length(s[0].mesh, s[0].landmarks.chin.y() - 0.05) + 0.03);
}

}  // namespace
}  // namespace fm
