#include "algo/features/face_measurements.h"

#include <cmath>
#include <utility>
#include <cstdio>
#include <limits>

#include "algo/features/geodesic_isoline.h"
#include "algo/features/sphere_section.h"
#include "algo/mesh/closest_point.h"

namespace fm {
namespace {

constexpr std::array<const char*, 4> kLandmarkNames{"left_eye", "right_eye", "nose_tip", "chin"};

std::string mm(double metres) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f mm", metres * 1e3);
  return buf;
}

Error boundary_error(const char* what, const char* shape, double radius_m, double boundary_m) {
  return make_error(ErrorCode::kBoundaryTooClose,
                    std::string(what) + ": the " + shape + " of radius " + mm(radius_m) +
                        " reaches the mesh boundary (nearest boundary point at " + mm(boundary_m) +
                        "): the scan falls short by " + mm(radius_m - boundary_m));
}

void fill_radii(double r_max, int steps, std::vector<double>& radii) {
  radii.resize(static_cast<std::size_t>(steps));
  for (int i = 1; i <= steps; ++i) radii[static_cast<std::size_t>(i - 1)] = r_max * i / steps;
}

double max_of(const std::vector<double>& v) {
  double m = 0.0;
  for (double x : v) m = std::max(m, x);
  return m;
}

// Frame of the face from its landmarks: `lateral` points to the subject's left, normal to the
// mid-sagittal plane through nose tip and chin; `up` from chin towards the eyes.
struct FaceFrame {
  Vec3 lateral, up;
};

FaceFrame face_frame(const FaceLandmarks& lm) {
  const Vec3 axis = (lm.nose_tip - lm.chin).normalized();
  Vec3 lateral = lm.left_eye - lm.right_eye;
  lateral = (lateral - lateral.dot(axis) * axis).normalized();
  Vec3 up = 0.5 * (lm.left_eye + lm.right_eye) - lm.chin;
  up = (up - up.dot(lateral) * lateral).normalized();
  return {lateral, up};
}

// Points of triangle (a, b, c) at distance r1 from c1 and r2 from c2: in the triangle's plane
// the two spheres are two circles; their intersections inside the triangle are returned.
int two_sphere_points(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& c1, double r1, const Vec3& c2,
                      double r2, std::array<Vec3, 2>& bary_out) {
  const Vec3 e1 = (b - a).normalized();
  const Vec3 n = (b - a).cross(c - a).normalized();
  const Vec3 e2 = n.cross(e1);
  auto to2d = [&](const Vec3& x) { return Vec2((x - a).dot(e1), (x - a).dot(e2)); };
  const double h1 = (c1 - a).dot(n), h2 = (c2 - a).dot(n);
  const double rho1_sq = r1 * r1 - h1 * h1, rho2_sq = r2 * r2 - h2 * h2;
  if (rho1_sq <= 0.0 || rho2_sq <= 0.0) return 0;
  const Vec2 p1 = to2d(c1), p2 = to2d(c2);
  const double dist = (p2 - p1).norm();
  if (dist <= 0.0) return 0;
  const double along = (rho1_sq - rho2_sq + dist * dist) / (2.0 * dist);
  const double off_sq = rho1_sq - along * along;
  if (off_sq < 0.0) return 0;
  const Vec2 dir = (p2 - p1) / dist;
  const Vec2 perp(-dir.y(), dir.x());
  const Vec2 B = to2d(b), C = to2d(c);
  const double det = B.x() * C.y() - B.y() * C.x();
  int n_out = 0;
  for (const double s : {-1.0, 1.0}) {
    const Vec2 x = p1 + along * dir + s * std::sqrt(off_sq) * perp;
    const double wb = (x.x() * C.y() - x.y() * C.x()) / det;
    const double wc = (B.x() * x.y() - B.y() * x.x()) / det;
    const double wa = 1.0 - wb - wc;
    if (wa >= 0.0 && wb >= 0.0 && wc >= 0.0) bary_out[static_cast<std::size_t>(n_out++)] = Vec3(wa, wb, wc);
    if (off_sq == 0.0) break;
  }
  return n_out;
}

}  // namespace

Result<SnappedLandmarks> snap_landmarks(const TriMesh& mesh, const FaceLandmarks& lm, double max_snap_m) {
  if (mesh.faces.empty()) return make_error(ErrorCode::kInvalidArgument, "landmarks: the mesh has no faces");
  SnappedLandmarks out;
  const std::array<const Vec3*, 4> in{&lm.left_eye, &lm.right_eye, &lm.nose_tip, &lm.chin};
  const std::array<Vec3*, 4> dst{&out.on_surface.left_eye, &out.on_surface.right_eye, &out.on_surface.nose_tip,
                                 &out.on_surface.chin};
  for (std::size_t i = 0; i < 4; ++i) {
    if (!in[i]->allFinite()) {
      return make_error(ErrorCode::kInvalidArgument, std::string("landmarks: ") + kLandmarkNames[i] + " is not finite");
    }
    const ClosestPoint cp = closest_point_on_mesh(mesh, *in[i]);
    if (cp.distance > max_snap_m) {
      return make_error(ErrorCode::kInvalidArgument, std::string("landmarks: ") + kLandmarkNames[i] + " is " +
                                                         mm(cp.distance) + " from the surface (more than " +
                                                         mm(max_snap_m) + "): it must lie on the skin");
    }
    *dst[i] = cp.position;
    out.where[i] = cp.where;
    out.snap_distance_m[i] = cp.distance;
  }
  if ((out.on_surface.left_eye - out.on_surface.right_eye).norm() <= 0.0) {
    return make_error(ErrorCode::kInvalidArgument, "landmarks: the two eyes coincide, D_eye is zero");
  }
  return out;
}

FaceMeasurer::FaceMeasurer(const TriMesh& mesh) : mesh_(mesh), topo_(mesh), geodesics_(mesh_, topo_) {}

FaceMeasurer::FaceMeasurer(const TriMesh& mesh, MeshTopology&& topology)
    : mesh_(mesh), topo_(std::move(topology)), geodesics_(mesh_, topo_) {}

Result<double> FaceMeasurer::morpho_e(const SnappedLandmarks& lm, const MeasurementParams& p,
                                      std::vector<double>& curve) {
  const Vec3& nose = lm.on_surface.nose_tip;
  const double d_eye = (lm.on_surface.left_eye - lm.on_surface.right_eye).norm();
  const double r_max = p.k_e * d_eye;
  const double boundary = distance_to_boundary(mesh_, topo_, nose);
  if (boundary <= r_max) return boundary_error("morpho_e", "sphere around the nose tip", r_max, boundary);
  fill_radii(r_max, p.steps, radii_);
  curve.resize(radii_.size());
  sphere_section_lengths(mesh_, nose, radii_, curve);
  return max_of(curve);
}

Result<double> FaceMeasurer::morpho_g(const SnappedLandmarks& lm, const MeasurementParams& p,
                                      std::vector<double>& curve) {
  const double d_eye = (lm.on_surface.left_eye - lm.on_surface.right_eye).norm();
  const double r_max = p.k_g * d_eye;
  // March a little past R_G so that every triangle straddling R_G has both ends settled.
  geodesics_.distances_from(lm.where[2], 1.1 * r_max, p.geodesic, field_);
  double boundary = std::numeric_limits<double>::infinity();
  for (const auto& loop : topo_.boundary_loops()) {
    for (VertexId v : loop) boundary = std::min(boundary, field_[ix(v)]);
  }
  if (boundary <= r_max) return boundary_error("morpho_g", "geodesic disk around the nose tip", r_max, boundary);
  fill_radii(r_max, p.steps, radii_);
  curve.resize(radii_.size());
  isoline_lengths(mesh_, field_, radii_, curve);
  return max_of(curve);
}

Result<double> FaceMeasurer::annuli(const SnappedLandmarks& lm, const MeasurementParams& p) {
  const Vec3& nose = lm.on_surface.nose_tip;
  const double d_eye = (lm.on_surface.left_eye - lm.on_surface.right_eye).norm();
  const double r_in = p.k_annulus_inner * d_eye, r_out = p.k_annulus_outer * d_eye;
  const double boundary = distance_to_boundary(mesh_, topo_, nose);
  if (boundary <= r_out) return boundary_error("annuli", "outer sphere around the nose tip", r_out, boundary);
  return annulus_area(mesh_, nose, r_in, r_out);
}

Result<AbResult> FaceMeasurer::ab(const SnappedLandmarks& lm, const MeasurementParams& p) {
  const FaceLandmarks& L = lm.on_surface;
  const double d_eye = (L.left_eye - L.right_eye).norm();
  const double r1 = p.lambda_nose * d_eye, r2 = p.lambda_chin * d_eye;
  // The candidates lie on the nose sphere's section, and the lowest on each side is taken (the
  // paper: below the ear lobes): all of those are found if the section is closed below the nose
  // tip, i.e. if no boundary below the nose tip's height lies within r1. Above it the section
  // may leave the scan (the forehead's top on large heads, issue 14: five foreign scans were
  // refused for a boundary 80-126 mm above the nose tip that AB never reaches).
  const FaceFrame frame = face_frame(L);
  const double boundary = distance_to_boundary_in_half_space(mesh_, topo_, L.nose_tip, -frame.up);
  if (boundary <= r1) return boundary_error("ab", "lower half of the sphere around the nose tip", r1, boundary);
  std::array<SurfacePoint, 2> best{};
  std::array<double, 2> best_height{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
  for (std::size_t f = 0; f < mesh_.num_faces(); ++f) {
    const Face& face = mesh_.faces[f];
    const Vec3& a = mesh_.vertices[ix(face[0])];
    const Vec3& b = mesh_.vertices[ix(face[1])];
    const Vec3& c = mesh_.vertices[ix(face[2])];
    const double near_n = std::min({(a - L.nose_tip).norm(), (b - L.nose_tip).norm(), (c - L.nose_tip).norm()});
    const double far_n = std::max({(a - L.nose_tip).norm(), (b - L.nose_tip).norm(), (c - L.nose_tip).norm()});
    const double edge = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
    if (near_n - edge > r1 || far_n < r1) continue;  // cheap reject: the nose sphere misses the face
    std::array<Vec3, 2> bary{};
    const int n = two_sphere_points(a, b, c, L.nose_tip, r1, L.chin, r2, bary);
    for (int i = 0; i < n; ++i) {
      const SurfacePoint sp{static_cast<FaceId>(f), bary[static_cast<std::size_t>(i)]};
      const Vec3 x = surface_position(mesh_, sp);
      const std::size_t side = (x - L.nose_tip).dot(frame.lateral) >= 0.0 ? 0 : 1;
      const double height = (x - L.chin).dot(frame.up);
      if (height < best_height[side]) {
        best_height[side] = height;
        best[side] = sp;
      }
    }
  }
  for (std::size_t side = 0; side < 2; ++side) {
    if (!std::isfinite(best_height[side])) {
      return make_error(ErrorCode::kNotFound, std::string("ab: the spheres around nose tip (") + mm(r1) +
                                                  ") and chin (" + mm(r2) + ") do not meet on the " +
                                                  (side == 0 ? "left" : "right") + " side of the face");
    }
  }
  AbResult out;
  out.length_m = geodesics_.distance_between(best[0], best[1], p.geodesic, field_, field_b_, path_);
  if (!std::isfinite(out.length_m)) {
    return make_error(ErrorCode::kNotFound, "ab: no path on the surface joins the two points");
  }
  out.points = {surface_position(mesh_, best[0]), surface_position(mesh_, best[1])};
  double lowest = std::min(best_height[0], best_height[1]);
  for (VertexId v : path_) lowest = std::min(lowest, (mesh_.vertices[ix(v)] - L.chin).dot(frame.up));
  out.path_lowest_below_chin_m = -lowest;
  out.below_chin = out.path_lowest_below_chin_m > 0.0;
  out.lambda_nose = p.lambda_nose;
  out.lambda_chin = p.lambda_chin;
  return out;
}

Result<FaceMeasurements> FaceMeasurer::measure(const FaceLandmarks& lm, const MeasurementParams& p) {
  if (p.steps < 1 || p.steps > 1000) return make_error(ErrorCode::kInvalidArgument, "measurements: steps must be in 1..1000");
  auto snapped = snap_landmarks(mesh_, lm, p.max_snap_m);
  if (!snapped) return std::move(snapped).error();
  FaceMeasurements m;
  m.landmarks = *snapped;
  m.geodesic = p.geodesic;
  m.d_eye_m = (snapped->on_surface.left_eye - snapped->on_surface.right_eye).norm();
  auto e = morpho_e(*snapped, p, m.morpho_e_curve_m);
  if (!e) return std::move(e).error();
  m.morpho_e_m = *e;
  auto g = morpho_g(*snapped, p, m.morpho_g_curve_m);
  if (!g) return std::move(g).error();
  m.morpho_g_m = *g;
  auto a = annuli(*snapped, p);
  if (!a) return std::move(a).error();
  m.annuli_m2 = *a;
  auto ab_r = ab(*snapped, p);
  if (!ab_r) return std::move(ab_r).error();
  m.ab = *ab_r;
  return m;
}

}  // namespace fm
