#include "algo/surface/compare_surfaces.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Cholesky>

#include "algo/surface/triangle_grid.h"

namespace fm {
namespace {

Vec3 face_normal(const TriMesh& m, FaceId f) {
  const Face& t = m.faces[ix(f)];
  const Vec3 n = (m.vertices[ix(t[1])] - m.vertices[ix(t[0])]).cross(m.vertices[ix(t[2])] - m.vertices[ix(t[0])]);
  const double len = n.norm();
  return len > 0.0 ? Vec3(n / len) : Vec3::Zero();
}

struct IcpState {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Vec3 t = Vec3::Zero();
};

// One point-to-plane Gauss-Newton step about `centre`; returns false if too few pairs.
bool icp_step(const TriMesh& a, const TriangleGrid& grid_b, const TriMesh& b, const Vec3& centre, double region_m,
              double reject_m, std::size_t stride, IcpState& s, double* rms, double* step) {
  Eigen::Matrix<double, 6, 6> JtJ = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 1> Jtr = Eigen::Matrix<double, 6, 1>::Zero();
  double sum2 = 0.0;
  std::int64_t pairs = 0;
  for (std::size_t i = 0; i < a.num_vertices(); i += stride) {
    const Vec3 p = s.R * a.vertices[i] + s.t;
    if ((p - centre).norm() > region_m) continue;
    ClosestPoint cp;
    if (!grid_b.closest_point(p, reject_m, cp)) continue;
    const Vec3 n = face_normal(b, cp.where.face);
    const Vec3 pc = p - centre;
    Eigen::Matrix<double, 6, 1> J;
    J << pc.cross(n), n;
    const double r = (p - cp.position).dot(n);
    JtJ += J * J.transpose();
    Jtr += J * r;
    sum2 += r * r;
    ++pairs;
  }
  if (pairs < 50) return false;
  *rms = std::sqrt(sum2 / static_cast<double>(pairs));
  const Eigen::Matrix<double, 6, 1> x = JtJ.ldlt().solve(-Jtr);
  const Vec3 w = x.head<3>(), tau = x.tail<3>();
  const double angle = w.norm();
  const Eigen::Matrix3d dR =
      angle > 0.0 ? Eigen::AngleAxisd(angle, w / angle).toRotationMatrix() : Eigen::Matrix3d::Identity();
  s.R = dR * s.R;
  s.t = dR * (s.t - centre) + centre + tau;
  *step = angle * 0.1 + tau.norm();  // ~ motion of a point 10 cm from the centre
  return true;
}

double quantile(const std::vector<double>& sorted, double q) {
  const double h = (static_cast<double>(sorted.size()) - 1.0) * q;
  const auto lo = static_cast<std::size_t>(std::floor(h));
  const std::size_t hi = std::min(lo + 1, sorted.size() - 1);
  return sorted[lo] + (h - static_cast<double>(lo)) * (sorted[hi] - sorted[lo]);
}

DistanceSummary summarise(std::vector<double>& d) {
  DistanceSummary s;
  s.count = static_cast<std::int64_t>(d.size());
  if (d.empty()) return s;
  std::sort(d.begin(), d.end());
  double sum = 0.0;
  for (double x : d) sum += x;
  s.mean = sum / static_cast<double>(d.size());
  double ss = 0.0;
  for (double x : d) ss += (x - s.mean) * (x - s.mean);
  s.sd = d.size() > 1 ? std::sqrt(ss / static_cast<double>(d.size() - 1)) : 0.0;
  s.median = quantile(d, 0.5);
  s.p95 = quantile(d, 0.95);
  s.max = d.back();
  return s;
}

// Area share of B's region (vertex areas = a third of the incident faces) within `dist` of A.
double completeness(const TriMesh& b, const TriangleGrid& grid_a, const Vec3& centre, double radius_m, double dist) {
  std::vector<double> vertex_area(b.num_vertices(), 0.0);
  for (std::size_t f = 0; f < b.num_faces(); ++f) {
    const double third = face_area(b, static_cast<FaceId>(f)) / 3.0;
    for (VertexId v : b.faces[f]) vertex_area[ix(v)] += third;
  }
  double total = 0.0, covered = 0.0;
  for (std::size_t v = 0; v < b.num_vertices(); ++v) {
    if ((b.vertices[v] - centre).norm() > radius_m) continue;
    total += vertex_area[v];
    ClosestPoint cp;
    if (grid_a.closest_point(b.vertices[v], dist, cp)) covered += vertex_area[v];
  }
  return total > 0.0 ? covered / total : 0.0;
}

}  // namespace

Result<SurfaceComparison> compare_surfaces(const TriMesh& a, const TriMesh& reference, const Vec3& reference_nose_tip,
                                           double radius_m, const CompareParams& params) {
  if (a.num_faces() == 0 || reference.num_faces() == 0 || !(radius_m > 0.0)) {
    return make_error(ErrorCode::kInvalidArgument, "compare_surfaces: empty mesh or radius <= 0");
  }
  const TriangleGrid grid_b(reference);
  const std::size_t stride =
      std::max<std::size_t>(1, a.num_vertices() / static_cast<std::size_t>(std::max(1, params.icp_max_samples)));
  IcpState s;
  SurfaceComparison out;
  double reject = params.icp_initial_distance_m;
  for (std::int32_t it = 0; it < params.icp_iterations; ++it) {
    double rms = 0.0, step = 0.0;
    if (!icp_step(a, grid_b, reference, reference_nose_tip, params.icp_region_factor * radius_m, reject, stride, s,
                  &rms, &step)) {
      return make_error(ErrorCode::kNumerical, "compare_surfaces: ICP found fewer than 50 pairs");
    }
    out.icp_iterations = it + 1;
    out.icp_rms_m = rms;
    reject = std::clamp(3.0 * rms, params.icp_min_distance_m, reject);
    if (step < 1e-9) break;
  }
  out.R_ref_a = s.R;
  out.t_ref_a = s.t;
  TriMesh moved = a;
  for (Vec3& v : moved.vertices) v = s.R * v + s.t;
  std::vector<double> dist;
  double signed_sum = 0.0;
  for (const Vec3& p : moved.vertices) {
    if ((p - reference_nose_tip).norm() > radius_m) continue;
    ClosestPoint cp;
    if (!grid_b.closest_point(p, 1e3, cp)) continue;
    dist.push_back(cp.distance);
    signed_sum += (p - cp.position).dot(face_normal(reference, cp.where.face));
  }
  if (dist.empty()) return make_error(ErrorCode::kNotFound, "compare_surfaces: A has no vertex in the region");
  out.signed_mean_m = signed_sum / static_cast<double>(dist.size());
  out.distance = summarise(dist);
  const TriangleGrid grid_a(moved);
  out.completeness = completeness(reference, grid_a, reference_nose_tip, radius_m, params.coverage_distance_m);
  return out;
}

}  // namespace fm
