#include "algo/surface/trim_to_observed.h"

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstdio>
#include <vector>

#include <gtest/gtest.h>

#include "algo/mesh/mesh_checks.h"
#include "algo/mesh/mesh_topology.h"
#include "algo/surface/poisson_reconstructor.h"
#include "algo/surface/smooth_mesh.h"
#include "algo/surface/triangle_grid.h"
#include "sim/head_generator.h"
#include "tests/algo/surface/surface_test_util.h"

namespace fm {
namespace {

struct FrontScan {
  sim::GeneratedHead head;
  std::vector<Vec3> pts, nrm;
};

const FrontScan& front_scan() {
  static const FrontScan scan = [] {
    FrontScan s;
    s.head = sim::generate_head(sim::HeadParams{});
    test::front_samples(s.head.mesh, 0.2, s.head.landmarks.chin.y() - 0.08, 0.001, 7u, s.pts, s.nrm);
    return s;
  }();
  return scan;
}

// Front half of a generated head with 1 mm noise along the normals -> Poisson (96^3, about 4 mm
// cells) -> trim. Tolerance of the face-region mean distance: the noise averages out over the
// ~100 samples per cell footprint (1 mm / 10), so what remains is the Poisson smoothing bias on
// the curved features (nose, lips), of order h^2 / (8 rho) with rho ~ 1 cm: ~0.2 mm, plus the
// piecewise-linear extraction; 0.5 mm is the bound.
TEST(TrimToObserved, FrontOfHeadGivesCleanFaceMesh) {
  const FrontScan& s = front_scan();
  PoissonConfig cfg;
  cfg.max_resolution = 96;
  cfg.cg_iterations = 30;
  cfg.max_points = s.pts.size();
  PoissonReconstructor rec(cfg);
  TriMesh closed;
  auto st = rec.reconstruct(s.pts, s.nrm, {}, closed);
  ASSERT_TRUE(st.ok()) << st.error().message;
  TrimParams tp;
  tp.density_radius_m = 2.0 * st->cell_m;
  auto trimmed = trim_to_observed(closed, s.pts, tp);
  ASSERT_TRUE(trimmed.ok()) << trimmed.error().message;
  const MeshTopology topo(*trimmed);
  const MeshReport rep = check_mesh(*trimmed, topo);
  EXPECT_TRUE(rep.is_clean_face_mesh()) << rep.summary();

  const TriangleGrid truth(s.head.mesh);
  const Vec3 nose = s.head.landmarks.nose_tip;
  double sum = 0.0;
  int n = 0;
  const std::size_t stride = std::max<std::size_t>(1, trimmed->num_vertices() / 2000);
  for (std::size_t i = 0; i < trimmed->num_vertices(); i += stride) {
    const Vec3& v = trimmed->vertices[i];
    if ((v - nose).norm() > 0.07) continue;
    ClosestPoint cp;
    ASSERT_TRUE(truth.closest_point(v, 0.05, cp));
    sum += cp.distance;
    ++n;
  }
  ASSERT_GT(n, 100);
  std::printf("%zu samples, h %.2f mm, closed %zu V, trimmed %zu V, face mean %.3f mm (%d vertices)\n", s.pts.size(),
              st->cell_m * 1e3, closed.num_vertices(), trimmed->num_vertices(), sum / n * 1e3, n);
  EXPECT_LT(sum / n, 0.5e-3);
}

// The trimmed mesh's topology the trim hands over is the one built from the result (so smoothing,
// the mesh check and the measurements can share it), and smoothing with it gives the same mesh.
void expect_same_topology(const MeshTopology& a, const MeshTopology& b, std::size_t nv, std::size_t nf) {
  ASSERT_EQ(a.edges().size(), b.edges().size());
  for (std::size_t e = 0; e < a.edges().size(); ++e) {
    const Edge &x = a.edges()[e], &y = b.edges()[e];
    ASSERT_TRUE(x.v0 == y.v0 && x.v1 == y.v1 && x.f0 == y.f0 && x.f1 == y.f1 && x.face_count == y.face_count) << "edge " << e;
  }
  for (std::size_t f = 0; f < nf; ++f) ASSERT_EQ(a.face_edges(static_cast<FaceId>(f)), b.face_edges(static_cast<FaceId>(f)));
  for (std::size_t v = 0; v < nv; ++v) {
    const auto id = static_cast<VertexId>(v);
    ASSERT_TRUE(std::ranges::equal(a.vertex_neighbors(id), b.vertex_neighbors(id))) << "vertex " << v;
    ASSERT_TRUE(std::ranges::equal(a.vertex_faces(id), b.vertex_faces(id))) << "vertex " << v;
    ASSERT_EQ(a.is_boundary_vertex(id), b.is_boundary_vertex(id));
  }
  EXPECT_EQ(a.boundary_loops(), b.boundary_loops());
  EXPECT_EQ(a.face_component(), b.face_component());
  EXPECT_EQ(a.num_components(), b.num_components());
}

// The front scan's Poisson mesh (64^3) and its cell.
struct PoissonCase {
  TriMesh mesh;
  double cell_m = 0.0;
};

PoissonCase front_poisson() {
  const FrontScan& s = front_scan();
  PoissonConfig cfg;
  cfg.max_resolution = 64;
  cfg.max_points = s.pts.size();
  PoissonReconstructor rec(cfg);
  PoissonCase c;
  auto st = rec.reconstruct(s.pts, s.nrm, {}, c.mesh);
  EXPECT_TRUE(st.ok()) << st.error().message;
  if (st.ok()) c.cell_m = st->cell_m;
  return c;
}

TEST(TrimToObserved, HandsOverTheTrimmedMeshsTopology) {
  const FrontScan& s = front_scan();
  const PoissonCase pc = front_poisson();
  ASSERT_GT(pc.cell_m, 0.0);
  const TriMesh& closed = pc.mesh;
  TrimParams tp;
  tp.density_radius_m = 2.0 * pc.cell_m;
  auto plain = trim_to_observed(closed, s.pts, tp);
  std::optional<MeshTopology> topo;
  auto shared = trim_to_observed(closed, s.pts, tp, topo);
  ASSERT_TRUE(plain.ok() && shared.ok());
  ASSERT_TRUE(topo.has_value());
  ASSERT_EQ(plain->vertices, shared->vertices);
  ASSERT_EQ(plain->faces, shared->faces);
  expect_same_topology(*topo, MeshTopology(*shared), shared->num_vertices(), shared->num_faces());

  smooth_taubin(*plain);
  smooth_taubin(*shared, *topo);
  EXPECT_EQ(plain->vertices, shared->vertices);  // bit for bit
  expect_same_topology(*topo, MeshTopology(*shared), shared->num_vertices(), shared->num_faces());

  // On an error the topology is reset.
  TriMesh tetrahedron;
  tetrahedron.vertices = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)};
  tetrahedron.faces = {Face{0, 2, 1}, Face{0, 1, 3}, Face{0, 3, 2}, Face{1, 2, 3}};
  const std::vector<Vec3> far{Vec3(10, 10, 10)};
  EXPECT_FALSE(trim_to_observed(tetrahedron, far, TrimParams{}, topo).ok());
  EXPECT_FALSE(topo.has_value());
}

// Poisson can close a second, small surface around stray samples (seen on reconstructions): an
// unobserved bubble inside the head must not come back as a "hole" to fill.
TEST(TrimToObserved, AnUnobservedSecondSurfaceIsDropped) {
  const FrontScan& s = front_scan();
  PoissonCase pc = front_poisson();
  ASSERT_GT(pc.cell_m, 0.0);
  TriMesh& mesh = pc.mesh;
  // An octahedron of radius 5 mm at the head centre, far from every sample, outward faces.
  const auto base = static_cast<VertexId>(mesh.num_vertices());
  const double r = 0.005;
  for (const Vec3& d : {Vec3(r, 0, 0), Vec3(-r, 0, 0), Vec3(0, r, 0), Vec3(0, -r, 0), Vec3(0, 0, r), Vec3(0, 0, -r)}) {
    mesh.vertices.push_back(d);
  }
  for (const auto& f : std::vector<std::array<int, 3>>{{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4},
                                                       {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}}) {
    mesh.faces.push_back(Face{base + f[0], base + f[1], base + f[2]});
  }
  TrimParams tp;
  tp.density_radius_m = 2.0 * pc.cell_m;
  auto trimmed = trim_to_observed(mesh, s.pts, tp);
  ASSERT_TRUE(trimmed.ok()) << trimmed.error().message;
  const MeshReport rep = check_mesh(*trimmed, MeshTopology(*trimmed));
  EXPECT_TRUE(rep.is_clean_face_mesh()) << rep.summary();
  for (const Vec3& v : trimmed->vertices) EXPECT_GT(v.norm(), 2.0 * r);
}

// V - E + F: 1 for a disk, 2 - 2 * handles - boundary loops in general.
std::int64_t euler_characteristic(const TriMesh& m) {
  const MeshTopology topo(m);
  return static_cast<std::int64_t>(m.num_vertices()) - static_cast<std::int64_t>(topo.edges().size()) +
         static_cast<std::int64_t>(m.num_faces());
}

FaceId face_nearest(const TriMesh& m, const Vec3& p) {
  FaceId best = -1;
  double best_d = 0.0;
  for (std::size_t f = 0; f < m.num_faces(); ++f) {
    const Face& t = m.faces[f];
    const double d = ((m.vertices[ix(t[0])] + m.vertices[ix(t[1])] + m.vertices[ix(t[2])]) / 3.0 - p).norm();
    if (best < 0 || d < best_d) best = static_cast<FaceId>(f), best_d = d;
  }
  return best;
}

// Cuts faces f1 = (a, b, c) and f2 = (d, e, g) out and joins the two triangular holes by a tube of
// six triangles, orientation kept: a handle, as Poisson makes of a tunnel a few cells wide.
void add_handle(TriMesh& m, FaceId f1, FaceId f2) {
  const Face h1 = m.faces[ix(f1)], h2 = m.faces[ix(f2)];
  m.faces.erase(m.faces.begin() + std::max(f1, f2));
  m.faces.erase(m.faces.begin() + std::min(f1, f2));
  const std::array<std::array<VertexId, 4>, 3> quads{{{h1[0], h1[1], h2[0], h2[1]},
                                                      {h1[1], h1[2], h2[2], h2[0]},
                                                      {h1[2], h1[0], h2[1], h2[2]}}};
  for (const auto& q : quads) {
    m.faces.push_back(Face{q[0], q[1], q[2]});
    m.faces.push_back(Face{q[0], q[2], q[3]});
  }
}


// The front scan's Poisson mesh (a handle is added to it by each test), the trim's parameters
// for it (the density radius two of its cells) and its trim without a handle.
class TrimHandle : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_GT(c.cell_m, 0.0);
    tp.density_radius_m = 2.0 * c.cell_m;
    auto p = trim_to_observed(c.mesh, s.pts, tp);
    ASSERT_TRUE(p.ok()) << p.error().message;
    plain = std::move(*p);
  }
  const FrontScan& s = front_scan();
  PoissonCase c = front_poisson();
  TrimParams tp;
  TriMesh plain;
};

// Poisson's surface can carry a small handle where the samples thin out (seen at the side of the
// neck on a 16-frame recording: the trim kept the face with a second boundary loop, the mouth of a
// handle whose other end was unobserved, so that its "hole" was part of the unobserved back and
// was not filled). A handle from the cheek to the unobserved back: the trim still gives a disk (one
// boundary loop, no handle), and loses little of the surface it gives without the handle.
TEST_F(TrimHandle, AHandleFromTheFaceToTheUnobservedBackIsCut) {
  ASSERT_EQ(euler_characteristic(plain), 1);
  const Vec3 cheek = s.head.landmarks.nose_tip + Vec3(0.045, 0.0, -0.03);
  const FaceId f1 = face_nearest(c.mesh, cheek);
  const FaceId f2 = face_nearest(c.mesh, s.head.landmarks.nose_tip + Vec3(0.0, 0.0, -0.3));
  const Vec3 back = c.mesh.vertices[ix(c.mesh.faces[ix(f2)][0])];
  for (const Vec3& v : plain.vertices) ASSERT_NE(v, back) << "the handle's far end must be unobserved";
  add_handle(c.mesh, f1, f2);
  ASSERT_EQ(euler_characteristic(c.mesh), euler_characteristic(front_poisson().mesh) - 2);  // one handle more

  auto trimmed = trim_to_observed(c.mesh, s.pts, tp);
  ASSERT_TRUE(trimmed.ok()) << trimmed.error().message;
  const MeshTopology topo(*trimmed);
  const MeshReport rep = check_mesh(*trimmed, topo);
  EXPECT_TRUE(rep.is_clean_face_mesh()) << rep.summary();
  EXPECT_EQ(rep.boundary_loops, 1);
  EXPECT_EQ(euler_characteristic(*trimmed), 1);  // a disk: no handle left
  EXPECT_GT(total_area(*trimmed), 0.98 * total_area(plain));  // the cut is a seam of faces, not a region
}

// A handle between the two cheeks, both ends observed: one boundary loop, genus 1. It is kept
// (the surface the clean-up gives, every face of it): cutting it would leave a seam through the
// face: on a foreign head (a handle at its nose, not examined further) that seam ran 2.4 mm from
// the nose tip and made every measurement's sphere reach the boundary.
TEST_F(TrimHandle, AHandleInsideTheFaceIsKept) {
  const Vec3 nose = s.head.landmarks.nose_tip;
  add_handle(c.mesh, face_nearest(c.mesh, nose + Vec3(0.045, 0.0, -0.03)), face_nearest(c.mesh, nose + Vec3(-0.045, 0.0, -0.03)));
  auto trimmed = trim_to_observed(c.mesh, s.pts, tp);
  ASSERT_TRUE(trimmed.ok()) << trimmed.error().message;
  const MeshReport rep = check_mesh(*trimmed, MeshTopology(*trimmed));
  EXPECT_TRUE(rep.is_clean_face_mesh()) << rep.summary();
  EXPECT_EQ(rep.boundary_loops, 1);
  EXPECT_EQ(euler_characteristic(*trimmed), -1);  // the handle is still there, no seam cut
  EXPECT_GE(total_area(*trimmed), total_area(plain));
}

TEST(TrimToObserved, ClosedSphereWithoutSamplesIsAnError) {
  TriMesh closed;
  closed.vertices = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)};
  closed.faces = {Face{0, 2, 1}, Face{0, 1, 3}, Face{0, 3, 2}, Face{1, 2, 3}};
  const std::vector<Vec3> far{Vec3(10, 10, 10)};
  auto r = trim_to_observed(closed, far, TrimParams{});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kNotFound);
}

TEST(PoissonReconstructor, DeterministicBitForBit) {
  const FrontScan& s = front_scan();
  PoissonConfig cfg;
  cfg.max_resolution = 48;
  cfg.max_points = s.pts.size();
  PoissonReconstructor rec1(cfg), rec2(cfg);
  TriMesh m1, m2, m3;
  ASSERT_TRUE(rec1.reconstruct(s.pts, s.nrm, {}, m1).ok());
  ASSERT_TRUE(rec2.reconstruct(s.pts, s.nrm, {}, m2).ok());
  ASSERT_TRUE(rec1.reconstruct(s.pts, s.nrm, {}, m3).ok());  // reuse of the same buffers
  ASSERT_EQ(m1.num_vertices(), m2.num_vertices());
  ASSERT_EQ(m1.num_vertices(), m3.num_vertices());
  ASSERT_EQ(m1.faces, m2.faces);
  ASSERT_EQ(m1.faces, m3.faces);
  for (std::size_t i = 0; i < m1.num_vertices(); ++i) {
    ASSERT_EQ(m1.vertices[i], m2.vertices[i]);
    ASSERT_EQ(m1.vertices[i], m3.vertices[i]);
  }
}

}  // namespace
}  // namespace fm
