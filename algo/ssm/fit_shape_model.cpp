#include "algo/ssm/fit_shape_model.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>
#include <string>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "algo/mesh/surface_apex.h"
#include "algo/surface/triangle_grid.h"

namespace fm::ssm {
namespace {

struct Pair {
  std::int32_t point = 0;  // model surface point (or a landmark row, for an anchor)
  Vec3 target = Vec3::Zero();
  Vec3 normal = Vec3::Zero();
  double distance = 0.0;
  double weight = 1.0;     // an anchor counts for many points (point to point: normal zero)
};

// The edges among the first n nodes.
std::vector<std::array<std::int32_t, 2>> edges_within(std::span<const std::array<std::int32_t, 2>> edges, std::int32_t n) {
  std::vector<std::array<std::int32_t, 2>> out;
  for (const auto& e : edges) {
    if (e[1] < n) out.push_back(e);
  }
  return out;
}

// Unit normals of a point cloud: the direction of least spread of each point's k nearest
// neighbours, turned away from the model frame's origin (near the head centre).
std::vector<Vec3> cloud_normals(std::span<const Vec3> pts, std::span<const std::array<std::int32_t, 2>> edges, const Vec3& inside) {
  std::vector<std::vector<std::int32_t>> nb(pts.size());
  for (const auto& e : edges) {
    nb[ix(e[0])].push_back(e[1]);
    nb[ix(e[1])].push_back(e[0]);
  }
  std::vector<Vec3> n(pts.size(), Vec3::UnitZ());
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (nb[i].size() < 3) continue;
    Vec3 c = pts[i];
    for (std::int32_t j : nb[i]) c += pts[ix(j)];
    c /= static_cast<double>(nb[i].size() + 1);
    Eigen::Matrix3d C = (pts[i] - c) * (pts[i] - c).transpose();
    for (std::int32_t j : nb[i]) C += (pts[ix(j)] - c) * (pts[ix(j)] - c).transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
    Vec3 v = es.eigenvectors().col(0);
    if (v.dot(pts[i] - inside) < 0.0) v = -v;
    n[i] = v.normalized();
  }
  return n;
}

class Fitter final : public TargetSurface {
 public:
  Fitter(const ShapeModel& m, const TriMesh& target, const FitParams& p)
      : m_(m), target_(target), p_(p), grid_(target), b_(Eigen::VectorXd::Zero(m.num_modes())) {
    // Boundary edges: the (min, max) vertex pairs that occur once among the face edges.
    std::vector<std::uint64_t> edges;
    edges.reserve(3 * target.num_faces());
    auto key = [](VertexId a, VertexId b) {
      return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(std::min(a, b))) << 32) |
             static_cast<std::uint32_t>(std::max(a, b));
    };
    for (const Face& t : target.faces) {
      for (int k = 0; k < 3; ++k) edges.push_back(key(t[static_cast<std::size_t>(k)], t[static_cast<std::size_t>((k + 1) % 3)]));
    }
    std::sort(edges.begin(), edges.end());
    std::vector<std::uint8_t> boundary_vertex(target.num_vertices(), 0);
    for (std::size_t i = 0; i < edges.size();) {
      std::size_t j = i + 1;
      while (j < edges.size() && edges[j] == edges[i]) ++j;
      if (j - i == 1) {
        boundary_vertex[edges[i] >> 32] = 1;
        boundary_vertex[edges[i] & 0xffffffffu] = 1;
      }
      i = j;
    }
    auto on_boundary = [&](VertexId v) { return boundary_vertex[ix(v)] != 0; };
    boundary_vertex_ = boundary_vertex;
    boundary_face_.resize(target.num_faces());
    normal_.assign(target.num_vertices(), Vec3::Zero());
    for (std::size_t f = 0; f < target.num_faces(); ++f) {
      const Face& t = target.faces[f];
      boundary_face_[f] = on_boundary(t[0]) || on_boundary(t[1]) || on_boundary(t[2]);
      const Vec3 n = (target.vertices[ix(t[1])] - target.vertices[ix(t[0])])
                         .cross(target.vertices[ix(t[2])] - target.vertices[ix(t[0])]);  // area-weighted
      for (VertexId v : t) normal_[ix(v)] += n;
    }
    for (Vec3& n : normal_) {
      if (n.norm() > 0.0) n.normalize();
    }
    sqrt_metric_w_ = std::sqrt(p.point_to_point_weight);
  }

  // Evenly spread subset of the model's surface points (golden-ratio stride over the index order).
  std::vector<std::int32_t> subset(std::int32_t count) const {
    const std::int32_t P = m_.num_surface_points;
    if (count <= 0 || count >= P) {
      std::vector<std::int32_t> all(static_cast<std::size_t>(P));
      std::iota(all.begin(), all.end(), 0);
      return all;
    }
    std::vector<std::int32_t> out;
    out.reserve(static_cast<std::size_t>(count));
    const double phi = 0.6180339887498949;
    for (std::int32_t i = 0; i < count; ++i) {
      const double u = std::fmod(0.5 + phi * static_cast<double>(i), 1.0);
      out.push_back(std::min(P - 1, static_cast<std::int32_t>(u * static_cast<double>(P))));
    }
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
    return out;
  }

  // TargetSurface (the non-rigid stage): the closest scan point off the boundary, with its normal.
  bool closest(const Vec3& x, double max_distance_m, Correspondence& out) const override {
    ClosestPoint cp;
    if (!grid_.closest_point(x, max_distance_m, cp) || boundary_face_[ix(cp.where.face)]) return false;
    const Face& t = target_.faces[ix(cp.where.face)];
    Vec3 n = cp.where.bary[0] * normal_[ix(t[0])] + cp.where.bary[1] * normal_[ix(t[1])] + cp.where.bary[2] * normal_[ix(t[2])];
    if (!(n.norm() > 0.0)) return false;
    out.point = cp.position;
    out.normal = n.normalized();
    return true;
  }

  Vec3 model_point(std::int32_t i) const { return m_.point(i, b_); }
  Vec3 instance(std::int32_t i) const { return T_.apply(model_point(i)); }

  // Pairs for `pts` within max_d, not on boundary faces; then the closest trim_keep share.
  void match(const std::vector<std::int32_t>& pts, double max_d, bool trim) {
    pairs_.clear();
    for (std::int32_t i : pts) {
      const Vec3 x = instance(i);
      ClosestPoint cp;
      if (!grid_.closest_point(x, max_d, cp)) continue;
      if (boundary_face_[ix(cp.where.face)]) continue;
      const Face& t = target_.faces[ix(cp.where.face)];
      Vec3 n = cp.where.bary[0] * normal_[ix(t[0])] + cp.where.bary[1] * normal_[ix(t[1])] + cp.where.bary[2] * normal_[ix(t[2])];
      if (n.norm() > 0.0) n.normalize();
      pairs_.push_back({i, cp.position, n, cp.distance});
    }
    if (trim && pairs_.size() > 10) {
      const auto keep = static_cast<std::size_t>(std::ceil(p_.trim_keep * static_cast<double>(pairs_.size())));
      std::nth_element(pairs_.begin(), pairs_.begin() + static_cast<std::ptrdiff_t>(keep - 1), pairs_.end(),
                       [](const Pair& a, const Pair& c) { return a.distance < c.distance || (a.distance == c.distance && a.point < c.point); });
      pairs_.resize(keep);
    }
    for (const auto& [row, target] : anchors_) {
      const Vec3 x = instance(row);
      pairs_.push_back({row, target, Vec3::Zero(), (x - target).norm(), p_.anchor_weight / p_.point_to_point_weight});
    }
  }

  double rms() const {  // of the surface pairs (not the anchors)
    double s = 0.0;
    std::size_t n = 0;
    for (const Pair& q : pairs_) {
      if (q.weight != 1.0) continue;
      s += q.distance * q.distance;
      ++n;
    }
    return n == 0 ? 0.0 : std::sqrt(s / static_cast<double>(n));
  }

  // sqrt(n n' + w I) applied to v.
  Vec3 metric_sqrt(const Vec3& n, const Vec3& v) const {
    return sqrt_metric_w_ * v + (std::sqrt(1.0 + p_.point_to_point_weight) - sqrt_metric_w_) * n * n.dot(v);
  }

  void pose_step(bool with_scale) {
    Vec3 centre = Vec3::Zero();
    std::vector<Vec3> x(pairs_.size());
    for (std::size_t k = 0; k < pairs_.size(); ++k) {
      x[k] = instance(pairs_[k].point);
      centre += x[k];
    }
    centre /= static_cast<double>(pairs_.size());
    Eigen::Matrix<double, 7, 7> A = Eigen::Matrix<double, 7, 7>::Zero();
    Eigen::Matrix<double, 7, 1> g = Eigen::Matrix<double, 7, 1>::Zero();
    for (std::size_t k = 0; k < pairs_.size(); ++k) {
      const Vec3 q = x[k] - centre, n = pairs_[k].normal;
      Eigen::Matrix<double, 3, 7> J;
      J.block<3, 3>(0, 0) << 0, q.z(), -q.y(), -q.z(), 0, q.x(), q.y(), -q.x(), 0;  // d(w x q)/dw = -[q]x
      J.block<3, 3>(0, 3).setIdentity();
      J.col(6) = q;
      Eigen::Matrix<double, 3, 7> MJ;
      const double sw = std::sqrt(pairs_[k].weight);
      for (int c = 0; c < 7; ++c) MJ.col(c) = sw * metric_sqrt(n, J.col(c));
      const Vec3 r = sw * metric_sqrt(n, x[k] - pairs_[k].target);
      A += MJ.transpose() * MJ;
      g += MJ.transpose() * r;
    }
    if (!with_scale) {
      A.row(6).setZero();
      A.col(6).setZero();
      A(6, 6) = 1.0;
      g[6] = 0.0;
    }
    A.diagonal().array() += 1e-12;
    const Eigen::Matrix<double, 7, 1> d = A.ldlt().solve(-g);
    const Vec3 w = d.head<3>();
    const double angle = w.norm();
    const Eigen::Matrix3d dR = angle > 0.0 ? Eigen::AngleAxisd(angle, w / angle).toRotationMatrix() : Eigen::Matrix3d::Identity();
    double ds = 1.0 + std::clamp(d[6], -0.2, 0.2);
    // The scale stays an adult head's (a start off the face -- on a chest, on the cut below the
    // shoulders -- otherwise shrinks the model onto a patch it fits everywhere).
    if (T_.scale * ds < p_.min_scale) ds = p_.min_scale / T_.scale;
    if (T_.scale * ds > p_.max_scale) ds = p_.max_scale / T_.scale;
    T_.R = dR * T_.R;
    T_.scale *= ds;
    T_.t = ds * (dR * (T_.t - centre)) + centre + d.segment<3>(3);
  }

  void shape_step(std::int32_t modes) {
    const std::int32_t K = std::min(modes, m_.num_modes());
    if (K <= 0) return;
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(K, K);
    Eigen::VectorXd g = Eigen::VectorXd::Zero(K);
    Eigen::MatrixXd J(3, K), MJ(3, K);
    Eigen::VectorXd b_rest = b_;
    b_rest.head(K).setZero();
    const bool has_rest = K < m_.num_modes();
    for (const Pair& q : pairs_) {
      const Eigen::Index r = 3 * static_cast<Eigen::Index>(q.point);
      J.noalias() = T_.scale * T_.R * m_.modes.block(r, 0, 3, K);
      const double sw = std::sqrt(q.weight);
      for (Eigen::Index c = 0; c < K; ++c) MJ.col(c) = sw * metric_sqrt(q.normal, J.col(c));
      // Residual with the modes beyond K kept as they are: e = c - T(mean + W_rest b_rest).
      Vec3 y = m_.mean.segment<3>(r);
      if (has_rest) y += m_.modes.middleRows(r, 3) * b_rest;
      const Vec3 base = T_.apply(y);
      const Vec3 e = sw * metric_sqrt(q.normal, q.target - base);
      A.noalias() += MJ.transpose() * MJ;
      g.noalias() += MJ.transpose() * e;
    }
    const double s2 = p_.noise_sigma_m * p_.noise_sigma_m;
    for (std::int32_t k = 0; k < K; ++k) A(k, k) += s2 / m_.variances[k];
    const Eigen::VectorXd bk = A.ldlt().solve(g);
    for (std::int32_t k = 0; k < K; ++k) {
      const double lim = p_.max_b_sd * std::sqrt(m_.variances[k]);
      b_[k] = std::clamp(bk[k], -lim, lim);
    }
  }

  // Most anterior target vertex along direction d.
  Vec3 extreme_vertex(const Vec3& d) const {
    Vec3 best = target_.vertices[0];
    double best_v = best.dot(d);
    for (const Vec3& v : target_.vertices) {
      if (v.dot(d) > best_v) {
        best_v = v.dot(d);
        best = v;
      }
    }
    return best;
  }

  // Hill climb to the local maximum of `dir` on the target: from `centre`, repeatedly the most
  // anterior vertex within step_m of the current point (and within midline_halfwidth of the
  // plane through `mid` with normal *plane_normal, if given), never farther than radius from
  // `centre`. A local maximum, not the ball's global one: from the chin it cannot jump to the
  // lower lip across the labiomental fold. Unchanged if no vertex qualifies.
  void refine(const Vec3& centre, double radius, const Vec3& dir, const Vec3* plane_normal, const Vec3& mid, Vec3& out) const {
    const double step = 0.003;
    Vec3 cur = centre;
    double cur_v = -1e300;
    for (int it = 0; it < 20; ++it) {
      bool moved = false;
      Vec3 best = cur;
      double best_v = cur_v;
      for (const Vec3& v : target_.vertices) {
        if ((v - cur).squaredNorm() > step * step || (v - centre).squaredNorm() > radius * radius) continue;
        if (plane_normal != nullptr && std::abs(plane_normal->dot(v - mid)) > p_.midline_halfwidth_m) continue;
        if (dir.dot(v) > best_v) {
          best_v = dir.dot(v);
          best = v;
          moved = true;
        }
      }
      if (!moved) break;
      cur = best;
      cur_v = best_v;
      out = cur;
    }
  }

  // The nose tip on the scan's own geometry: the most anterior vertex (along `dir`) off the
  // boundary within `radius` of `centre` (the global maximum there, not a local one: the model's
  // nose may sit on the upper lip of a face outside its span). Unchanged if none qualifies.
  bool nose_extremum(const Vec3& centre, double radius, const Vec3& dir, Vec3& out) const {
    std::int32_t best = -1;
    double best_v = -1e300;
    for (std::size_t v = 0; v < target_.vertices.size(); ++v) {
      if (boundary_vertex_[v] || (target_.vertices[v] - centre).squaredNorm() > radius * radius) continue;
      if (dir.dot(target_.vertices[v]) > best_v) {
        best_v = dir.dot(target_.vertices[v]);
        best = static_cast<std::int32_t>(v);
      }
    }
    if (best < 0) return false;
    out = target_.vertices[ix(best)];
    out = surface_apex(out, dir, p_.nose_apex_sigma_m);
    return true;
  }

  // The apex of the scan about its vertex `top` along `dir` (paraboloid_apex, boundary vertices
  // left out), projected onto the scan; `top` where there is none.
  Vec3 surface_apex(const Vec3& top, const Vec3& dir, double sigma) const {
    if (sigma <= 0.0) return top;
    const auto apex = paraboloid_apex(target_.vertices, boundary_vertex_, top, dir, sigma);
    ClosestPoint cp;
    return apex && grid_.closest_point(*apex, 0.002, cp) ? cp.position : top;
  }

  // The domes of one eye's region (FitParams::refine_eyes): the height field h(u, v) of the
  // front-most scan surface in the face frame (x, y, z) around `centre`, then every cell within
  // eye_search_radius_m, beside the nose, that is a local maximum of h over +-1.5 mm (cells
  // higher by more than the wall step are a lid's edge, not a neighbour) and whose eight rays
  // each fall within [eye_min_dome_m, eye_max_dome_m] or meet a wall, three at least falling.
  struct EyeCandidate {
    Vec3 at = Vec3::Zero();  // the scan point
    int falls = 0;           // rays that fall (the others meet a lid's edge)
    double fall = 0.0;       // the least fall of those
  };

  // The front-most scan surface over a square grid in the face frame (x, y, z) about `centre`:
  // (2 half + 1)^2 cells of `cell` (row-major, j along y), each the greatest height z.(p - centre)
  // of the triangles covering the cell's centre; kNoHeight where none does.
  static constexpr double kNoHeight = -1e300;
  std::vector<double> front_heights(const Vec3& centre, const Vec3& x, const Vec3& y, const Vec3& z, double cell, int half) const {
    const int n = 2 * half + 1;
    std::vector<double> h(static_cast<std::size_t>(n) * static_cast<std::size_t>(n), kNoHeight);
    auto at = [&](int i, int j) -> double& { return h[static_cast<std::size_t>(j) * static_cast<std::size_t>(n) + static_cast<std::size_t>(i)]; };
    for (const Face& t : target_.faces) {
      std::array<double, 3> u{}, v{}, w{};
      for (std::size_t c = 0; c < 3; ++c) {
        const Vec3 d = target_.vertices[ix(t[c])] - centre;
        u[c] = d.dot(x) / cell + half;
        v[c] = d.dot(y) / cell + half;
        w[c] = d.dot(z);
      }
      const int i0 = std::max(0, static_cast<int>(std::ceil(std::min({u[0], u[1], u[2]}))));
      const int i1 = std::min(n - 1, static_cast<int>(std::floor(std::max({u[0], u[1], u[2]}))));
      const int j0 = std::max(0, static_cast<int>(std::ceil(std::min({v[0], v[1], v[2]}))));
      const int j1 = std::min(n - 1, static_cast<int>(std::floor(std::max({v[0], v[1], v[2]}))));
      if (i0 > i1 || j0 > j1) continue;
      const double area = (u[1] - u[0]) * (v[2] - v[0]) - (u[2] - u[0]) * (v[1] - v[0]);
      if (std::abs(area) < 1e-12) continue;
      for (int j = j0; j <= j1; ++j) {
        for (int i = i0; i <= i1; ++i) {
          const double b1 = ((i - u[0]) * (v[2] - v[0]) - (u[2] - u[0]) * (j - v[0])) / area;
          const double b2 = ((u[1] - u[0]) * (j - v[0]) - (i - u[0]) * (v[1] - v[0])) / area;
          const double b0 = 1.0 - b1 - b2;
          if (b0 < -1e-9 || b1 < -1e-9 || b2 < -1e-9) continue;
          at(i, j) = std::max(at(i, j), b0 * w[0] + b1 * w[1] + b2 * w[2]);
        }
      }
    }
    return h;
  }

  std::vector<EyeCandidate> eye_domes(const Vec3& centre, const Vec3& nose, const Vec3& x, const Vec3& y, const Vec3& z) const {
    const double cell = p_.eye_cell_m, reach = p_.eye_search_radius_m + p_.eye_dome_scale_m + 0.002;
    const int half = static_cast<int>(std::ceil(reach / cell));
    const int n = 2 * half + 1;
    constexpr double kNone = kNoHeight;
    std::vector<double> h = front_heights(centre, x, y, z, cell, half);
    auto at = [&](int i, int j) -> double& { return h[static_cast<std::size_t>(j) * static_cast<std::size_t>(n) + static_cast<std::size_t>(i)]; };
    const int d = static_cast<int>(std::lround(p_.eye_dome_scale_m / cell));
    const int dd = static_cast<int>(std::lround(p_.eye_dome_scale_m / cell / std::numbers::sqrt2));
    const int peak = static_cast<int>(std::lround(0.0015 / cell));
    const int search = static_cast<int>(std::floor(p_.eye_search_radius_m / cell));
    // A step up by more than this is the edge of a lid over a deep-set eye (or of a glasses
    // frame), not the dome's own surface: it is neither a higher neighbour nor a fall.
    const double kWall = 0.0015;
    // A ray that falls by more than this leaves the surface it started on (a glasses frame's
    // rim, 2 mm thick, 10-15 mm in front of the face; a lid's edge above a deep socket): an
    // eyeball's or cornea's dome falls by 0.6-1.1 mm there, 2 mm at the most with the tilt.
    const double kSteep = 0.003;
    const std::array<std::array<int, 2>, 8> rays{{{d, 0}, {dd, dd}, {0, d}, {-dd, dd}, {-d, 0}, {-dd, -dd}, {0, -d}, {dd, -dd}}};
    std::vector<EyeCandidate> out;
    for (int j = half - search; j <= half + search; ++j) {
      for (int i = half - search; i <= half + search; ++i) {
        if ((i - half) * (i - half) + (j - half) * (j - half) > search * search) continue;
        const double hc = at(i, j);
        if (hc <= kNone) continue;
        // An eye lies beside the nose, not on its flank.
        if (std::abs((centre - nose).dot(x) + (i - half) * cell) < p_.eye_min_lateral_m) continue;
        // Eight rays of eye_dome_scale_m, in four opposite pairs: each pair's mean fall -- the
        // dome's curvature, whatever the tilt of the fitted frame against the face (a tilt adds
        // to one ray what it takes from the other: 15 deg moves a 4 mm ray's end by 1.1 mm,
        // more than a cornea's fall) -- must be at least eye_min_dome_m; a ray that meets a wall
        // first (a lid's edge) leaves its pair to the other ray alone; at least three rays must
        // fall; the score is the least pair's fall.
        std::array<double, 8> ray{};
        for (std::size_t r = 0; r < rays.size(); ++r) {
          const auto [di, dj] = rays[r];
          // A cell the scan does not cover (a small hole, a gap of the raster) is stepped over;
          // the ray's fall is taken at its last covered cell in the outer half (none: -inf).
          ray[r] = -1e300;
          for (int k = 1; k <= d; ++k) {
            const double v = at(i + (di * k + (di * k > 0 ? d / 2 : -d / 2)) / d, j + (dj * k + (dj * k > 0 ? d / 2 : -d / 2)) / d);
            if (v <= kNone) continue;
            if (v > hc + kWall) {
              ray[r] = 1e300;  // a wall
              break;
            }
            if (2 * k >= d) ray[r] = hc - v;
          }
        }
        double fall = 1e300;
        int falls = 0;
        for (std::size_t r = 0; r < 4 && fall >= 0.0; ++r) {
          const double a = ray[r], b = ray[r + 4];
          const bool wall_a = a >= 1e300, wall_b = b >= 1e300;
          if (wall_a && wall_b) continue;
          const double pair = wall_a ? b : wall_b ? a : 0.5 * (a + b);
          falls += (wall_a ? 0 : 1) + (wall_b ? 0 : 1);
          const bool steep = (!wall_a && a > kSteep) || (!wall_b && b > kSteep);
          fall = pair < p_.eye_min_dome_m || steep ? -1.0 : std::min(fall, pair);
        }
        if (falls < 3) fall = -1.0;
        bool top = true;
        for (int q = -peak; q <= peak && top; ++q) {
          for (int r = -peak; r <= peak && top; ++r) {
            const double v = at(i + r, j + q);
            top = v <= hc || v > hc + kWall;
          }
        }
        if (!top || fall < p_.eye_min_dome_m || fall > p_.eye_max_dome_m) continue;
        const Vec3 q = centre + (i - half) * cell * x + (j - half) * cell * y + hc * z;
        ClosestPoint cp;
        if (grid_.closest_point(q, 0.002, cp)) out.push_back({cp.position, falls, fall});
      }
    }
    return out;
  }

  // How far the front-most scan surface on the line through p along z lies in front of p
  // (x, y, z: the face frame); kNoHeight if the line misses the scan.
  double front_depth(const Vec3& p, const Vec3& x, const Vec3& y, const Vec3& z) const {
    return front_heights(p, x, y, z, p_.eye_cell_m, 0).front();
  }

  // The eyes as a pair (FitParams::refine_eyes): of the two sides' domes, the pair with the
  // most falling rays (whole domes before domes against a lid's edge), then the most
  // symmetric about the nose tip's mid-sagittal plane (level, and equally far to either side:
  // a brow or a lid edge on one side has no twin on the other), then the larger least fall.
  // Returns false (eyes unchanged) if either side has no dome.
  bool eye_pair(const std::array<Vec3, 2>& start, const Vec3& nose, const Vec3& x, const Vec3& y, const Vec3& z,
                std::array<Vec3, 2>& eyes, std::array<double, 2>& fall) const {
    const auto left = eye_domes(start[0], nose, x, y, z), right = eye_domes(start[1], nose, x, y, z);
    const EyeCandidate* best_l = nullptr;
    const EyeCandidate* best_r = nullptr;
    int best_falls = 0;
    double best_asym = 0.0, best_fall = 0.0;
    for (const EyeCandidate& l : left) {
      for (const EyeCandidate& r : right) {
        const int falls = l.falls + r.falls;
        const Vec3 dl = l.at - nose, dr = r.at - nose;
        const double asym = std::abs(dl.dot(y) - dr.dot(y)) + std::abs(dl.dot(x) + dr.dot(x));
        const double f = std::min(l.fall, r.fall);
        const bool better = best_l == nullptr || falls > best_falls ||
                            (falls == best_falls && (asym < best_asym - 1e-4 || (asym < best_asym + 1e-4 && f > best_fall)));
        if (!better) continue;
        best_l = &l;
        best_r = &r;
        best_falls = falls;
        best_asym = asym;
        best_fall = f;
      }
    }
    if (best_l == nullptr) return false;
    eyes = {best_l->at, best_r->at};
    fall = {best_l->fall, best_r->fall};
    return true;
  }

  // The chin on the scan's mid-sagittal profile below the lips: the section of the scan with
  // the plane through the nose tip with normal `x` gives the profile h(s) = z . (p - nose)
  // against the height s = y . (p - nose) (0.5 mm bins, the front-most section point per bin,
  // smoothed over 1.5 mm). Between 30 and 130 mm below the nose tip, the chin is the lowest
  // maximum of h (over +-2 mm) from which the profile falls by 8 mm -- under the chin, into the
  // neck -- without rising again on the way (below a lip it rises to the chin, however deep the
  // mentolabial groove): the most anterior point of the chin below the lips, as the landmark is
  // defined; or, the chin's underside unseen, the lowest maximum just above the profile's end
  // that stands out of its groove (see kEnd). Returns false (out unchanged) if there is none.
  bool chin_on_profile(const Vec3& nose, const Vec3& x, const Vec3& y, const Vec3& z, Vec3& out) const {
    constexpr double kBin = 0.0005, kTop = -0.030, kBottom = -0.13;
    constexpr int kBins = static_cast<int>((kTop - kBottom) / kBin);
    // The section of the scan with the plane: per triangle crossing it, a segment in (s, h);
    // the profile at each bin centre is the front-most segment covering it.
    std::vector<double> h(kBins, -1e300);
    for (std::size_t f = 0; f < target_.faces.size(); ++f) {
      if (boundary_face_[f]) continue;
      const Face& t = target_.faces[f];
      std::array<Vec3, 3> d{};
      std::array<double, 3> w{};
      for (std::size_t c = 0; c < 3; ++c) {
        d[c] = target_.vertices[ix(t[c])] - nose;
        w[c] = d[c].dot(x);
      }
      if (std::min({w[0], w[1], w[2]}) > 0.0 || std::max({w[0], w[1], w[2]}) < 0.0) continue;
      std::array<Vec3, 2> cut{};
      int n = 0;
      for (std::size_t c = 0; c < 3 && n < 2; ++c) {
        const std::size_t e = (c + 1) % 3;
        if ((w[c] < 0.0) == (w[e] < 0.0) || w[c] == w[e]) continue;
        cut[static_cast<std::size_t>(n++)] = d[c] + (d[e] - d[c]) * (w[c] / (w[c] - w[e]));
      }
      if (n < 2) continue;
      const double s0 = cut[0].dot(y), s1 = cut[1].dot(y), h0 = cut[0].dot(z), h1 = cut[1].dot(z);
      const int b_lo = std::max(0, static_cast<int>(std::ceil((kTop - std::max(s0, s1)) / kBin - 0.5)));
      const int b_hi = std::min(kBins - 1, static_cast<int>(std::floor((kTop - std::min(s0, s1)) / kBin - 0.5)));
      for (int b = b_lo; b <= b_hi; ++b) {
        const double sb = kTop - (b + 0.5) * kBin;
        const double a = s1 != s0 ? (sb - s0) / (s1 - s0) : 0.0;
        h[ix(b)] = std::max(h[ix(b)], h0 + a * (h1 - h0));
      }
    }
    constexpr double kNone = -1e300;
    std::vector<double> sm(kBins, kNone);
    for (int b = 1; b + 1 < kBins; ++b) {
      if (h[ix(b - 1)] > kNone && h[ix(b)] > kNone && h[ix(b + 1)] > kNone) sm[ix(b)] = (h[ix(b - 1)] + h[ix(b)] + h[ix(b + 1)]) / 3.0;
    }
    constexpr int kPeak = 4;  // +-2 mm
    constexpr double kFall = 0.008, kRise = 0.0005;
    // The chin's underside unseen (a sensor at face height, a full face): a maximum at most
    // kEnd above the profile's end that stands kGroove out of the groove above it is the chin.
    // A maximum below which the profile, past a groove (kBack + kGroove deep), comes forward
    // again to within kBack of it is not: that is the chin below a lip, found or not.
    constexpr double kEnd = 0.006, kGroove = 0.003, kBack = 0.004;
    int last = -1;  // the profile's lowest covered bin
    for (int b = 0; b < kBins; ++b) {
      if (sm[ix(b)] > kNone) last = b;
    }
    for (int b = kBins - kPeak - 1; b >= kPeak; --b) {  // from the bottom up: the lowest qualifying maximum
      if (sm[ix(b)] <= kNone) continue;
      bool peak = true;
      for (int k = -kPeak; k <= kPeak && peak; ++k) peak = sm[ix(b + k)] <= kNone || sm[ix(b + k)] <= sm[ix(b)];
      if (!peak) continue;
      bool chin = false, rose = false;
      double lowest = sm[ix(b)];
      for (int k = b + 1; k < kBins; ++k) {
        if (sm[ix(k)] <= kNone) continue;
        if (sm[ix(k)] <= sm[ix(b)] - kFall) {
          chin = true;
          break;
        }
        lowest = std::min(lowest, sm[ix(k)]);
        if (sm[ix(k)] > lowest + kRise) {  // the profile rises again: a feature below (a lip above the chin)
          rose = true;
          break;
        }
      }
      if (!chin && !rose && (last - b) * kBin <= kEnd) {
        double groove = sm[ix(b)];
        for (int k = b - 1; k >= 0 && sm[ix(k)] <= sm[ix(b)]; --k) {
          if (sm[ix(k)] > kNone) groove = std::min(groove, sm[ix(k)]);
        }
        chin = sm[ix(b)] - groove >= kGroove;
      }
      bool fallen = false;  // below sm[b] - kBack - kGroove: past a groove
      for (int k = b + 1; k < kBins && chin; ++k) {
        if (sm[ix(k)] <= kNone) continue;
        fallen = fallen || sm[ix(k)] < sm[ix(b)] - kBack - kGroove;
        chin = !fallen || sm[ix(k)] < sm[ix(b)] - kBack;
      }
      if (!chin) continue;
      // The surface point of the peak bin's profile point.
      const Vec3 q = nose + (kTop - (b + 0.5) * kBin) * y + h[ix(b)] * z;
      ClosestPoint cp;
      if (h[ix(b)] <= kNone || !grid_.closest_point(q, 0.002, cp)) continue;
      out = cp.position;
      return true;
    }
    return false;
  }

  std::size_t count_within(double d) const {
    return static_cast<std::size_t>(std::count_if(pairs_.begin(), pairs_.end(), [d](const Pair& q) { return q.distance < d; }));
  }

  struct Start {
    Similarity T;
    std::size_t count = 0;
    double rms = 0.0;
    Vec3 nose = Vec3::Zero();  // the model's nose tip there
  };

  // The initial poses (FitParams::initial_pitch_deg x initial_yaw_deg, refined pose only), best
  // first (most pairs within 3 mm, then the lower rms); of those whose model noses lie within
  // start_separation_m of a better one's, only the better (the same start).
  Result<std::vector<Start>> initial_poses() {
    const auto pts = subset(p_.initial_points);
    const Vec3 nose = m_.point(m_.num_surface_points + 2, b_);
    std::vector<Start> all;
    const double deg = std::numbers::pi / 180.0;
    for (double pitch : p_.initial_pitch_deg) {
      for (double yaw : p_.initial_yaw_deg) {
        T_ = Similarity{};
        T_.R = (Eigen::AngleAxisd(yaw * deg, Vec3::UnitY()) * Eigen::AngleAxisd(pitch * deg, Vec3::UnitX())).toRotationMatrix();
        T_.t = extreme_vertex(T_.R * Vec3::UnitZ()) - T_.R * nose;
        double max_d = p_.initial_max_distance_m;
        bool ok = true;
        for (std::int32_t it = 0; it < p_.initial_iterations; ++it) {
          match(pts, max_d, true);
          if (pairs_.size() < 30) {
            ok = false;
            break;
          }
          pose_step(false);
          max_d = std::clamp(3.0 * rms(), p_.min_max_distance_m, p_.initial_max_distance_m);
          ++iterations_;
        }
        if (!ok) continue;
        match(pts, p_.initial_max_distance_m, false);
        all.push_back({T_, count_within(0.003), rms(), T_.apply(nose)});
      }
    }
    if (all.empty()) return make_error(ErrorCode::kNumerical, "shape model fit: no initial pose puts the model near the mesh");
    std::stable_sort(all.begin(), all.end(), [](const Start& a, const Start& c) { return a.count > c.count || (a.count == c.count && a.rms < c.rms); });
    std::vector<Start> out;
    for (const Start& c : all) {
      const bool apart = std::all_of(out.begin(), out.end(), [&](const Start& o) { return (o.nose - c.nose).norm() > p_.start_separation_m; });
      if (apart) out.push_back(c);
    }
    return out;
  }

  Status iterate(const std::vector<FitLevel>& levels, double& max_d) {
    for (const FitLevel& level : levels) {
      const auto pts = subset(level.points);
      for (std::int32_t it = 0; it < level.iterations; ++it) {
        match(pts, max_d, true);
        if (pairs_.size() < 30) {
          return make_error(ErrorCode::kNumerical, "shape model fit: only " + std::to_string(pairs_.size()) +
                                                       " model points found the mesh (not a face, or too far off)");
        }
        pose_step(true);
        shape_step(level.modes);  // same pairs: the pose step moved the model by less than their spacing
        max_d = std::clamp(3.0 * rms(), p_.min_max_distance_m, p_.initial_max_distance_m);
        ++iterations_;
      }
    }
    return {};
  }

  // The levels, then the anchors, from the current pose.
  Status fit_from_here() {
    double max_d = std::clamp(3.0 * 0.003, p_.min_max_distance_m, p_.initial_max_distance_m);
    if (auto s = iterate(p_.levels, max_d); !s) return s;
    if (p_.anchor_nose_and_chin && p_.refine_nose_and_chin) {
      // Anchors: the nose tip and the chin found on the scan's geometry pull the model's
      // landmark rows, and the fit goes on with them (a face outside the model's span otherwise
      // settles with the model's nose on its upper lip, and its eyes wherever that puts them).
      const Vec3 z = T_.R * Vec3::UnitZ(), x = T_.R * Vec3::UnitX(), y = T_.R * Vec3::UnitY();
      const std::int32_t P = m_.num_surface_points;
      Vec3 nose = instance(P + 2), chin = instance(P + 3);
      nose_extremum(nose, p_.nose_search_radius_m, z, nose);
      anchors_.push_back({P + 2, nose});
      if (chin_on_profile(nose, x, y, z, chin)) anchors_.push_back({P + 3, chin});
      const Status s = iterate(p_.anchor_levels, max_d);
      anchors_.clear();
      if (!s) return s;
    }
    return {};
  }

  // The share of the model points `all` with a non-boundary pair within inlier_distance_m; the
  // pairs stay in pairs_.
  double inlier_share(const std::vector<std::int32_t>& all) {
    match(all, p_.inlier_distance_m, false);
    return static_cast<double>(pairs_.size()) / static_cast<double>(all.size());
  }

  // Each of the first `starts` initial poses fitted through the levels, kept in decreasing
  // order of their inlier shares (a face whose chin is as prominent as its nose draws a start
  // with the model's nose on the chin, which finds as many close pairs at first and ends with
  // a third of the model off the scan: inlier shares 0.31-0.71 on the foreign scans where it
  // won); the current state is the first's.
  struct Fitted {
    Similarity T;
    Eigen::VectorXd b;
    double share = 0.0;
  };
  Status run() {
    auto starts = initial_poses();
    if (!starts) return std::move(starts).error();
    const std::size_t n = std::min(starts->size(), static_cast<std::size_t>(std::max(1, p_.starts)));
    const auto all = subset(0);
    Status last{};
    fitted_.clear();
    for (std::size_t k = 0; k < n; ++k) {
      T_ = (*starts)[k].T;
      b_.setZero();
      if (Status s = fit_from_here(); !s) {
        last = std::move(s);
        continue;
      }
      fitted_.push_back({T_, b_, inlier_share(all)});
    }
    if (fitted_.empty()) return last;
    std::stable_sort(fitted_.begin(), fitted_.end(), [](const Fitted& a, const Fitted& c) { return a.share > c.share; });
    use(0);
    return {};
  }

  std::size_t fitted() const { return fitted_.size(); }
  void use(std::size_t k) {
    T_ = fitted_[k].T;
    b_ = fitted_[k].b;
  }

  ShapeFit result() {
    ShapeFit out;
    const auto all = subset(0);
    out.inlier_share = inlier_share(all);
    std::vector<std::uint8_t> inlier(all.size(), 0);
    std::vector<double> dist(all.size(), 0.0);
    for (const Pair& q : pairs_) {
      inlier[ix(q.point)] = 1;
      dist[ix(q.point)] = q.distance;
    }
    // rms of the closest trim_keep share of the inlier pairs (the same pairs: one query pass).
    std::vector<double> d2;
    d2.reserve(pairs_.size());
    for (const Pair& q : pairs_) d2.push_back(q.distance * q.distance);
    std::sort(d2.begin(), d2.end());
    const auto keep = static_cast<std::size_t>(std::ceil(p_.trim_keep * static_cast<double>(d2.size())));
    double s2 = 0.0;
    for (std::size_t k = 0; k < keep; ++k) s2 += d2[k];
    out.rms_m = keep > 0 ? std::sqrt(s2 / static_cast<double>(keep)) : 0.0;
    out.T_target_model = T_;
    out.b = b_;
    out.iterations = iterations_;
    const FaceLandmarks lm_model = m_.landmarks(b_);
    const std::array<Vec3, 4> lm{lm_model.left_eye, lm_model.right_eye, lm_model.nose_tip, lm_model.chin};
    std::array<Vec3, 4> on_model{}, on_target{};
    for (std::size_t j = 0; j < 4; ++j) on_model[j] = T_.apply(lm[j]);
    std::array<Vec3, 4> start = on_model;  // where projection and refinement start
    if (p_.nonrigid) {
      // The instance's surface points, then its landmarks, as the template of the non-rigid stage.
      const std::int32_t P = m_.num_surface_points;
      std::vector<Vec3> nodes(static_cast<std::size_t>(P) + 4);
      for (std::int32_t i = 0; i < P; ++i) nodes[ix(i)] = instance(i);
      for (std::size_t j = 0; j < 4; ++j) nodes[static_cast<std::size_t>(P) + j] = on_model[j];
      const auto edges = knn_edges(nodes, P, p_.nonrigid_params.neighbours);
      const std::vector<Vec3> normals = cloud_normals(std::span<const Vec3>(nodes.data(), static_cast<std::size_t>(P)),
                                                      edges_within(edges, P), T_.apply(Vec3::Zero()));
      auto reg = nonrigid_icp(nodes, normals, P, edges, *this, p_.nonrigid_params);
      if (reg) {
        out.nonrigid = true;
        out.nonrigid_rms_m = reg->rms_m;
        out.nonrigid_inlier_share = reg->inlier_share;
        for (std::size_t j = 0; j < 4; ++j) start[j] = reg->nodes[static_cast<std::size_t>(P) + j];
      }
    }
    for (std::size_t j = 0; j < 4; ++j) {
      ClosestPoint cp;
      out.projected[j] = grid_.closest_point(start[j], p_.landmark_max_projection_m, cp);  // landmark -> surface
      on_target[j] = out.projected[j] ? cp.position : start[j];
      out.projection_distance_m[j] = (on_target[j] - start[j]).norm();
      std::int32_t near = 0, good = 0;
      double local2 = 0.0;
      for (std::int32_t i : all) {
        if ((model_point(i) - lm[j]).norm() > p_.confidence_radius_m) continue;
        ++near;
        if (inlier[ix(i)]) {
          ++good;
          local2 += dist[ix(i)] * dist[ix(i)];
        }
      }
      const double share = near > 0 ? static_cast<double>(good) / near : 0.0;
      const double local_rms = good > 0 ? std::sqrt(local2 / good) : p_.inlier_distance_m;
      const double dp = out.projected[j] ? out.projection_distance_m[j] : p_.landmark_max_projection_m;
      out.confidence[j] = share * std::exp(-0.5 * std::pow(local_rms / 0.002, 2)) * std::exp(-0.5 * std::pow(dp / 0.003, 2));
    }
    const Vec3 z = T_.R * Vec3::UnitZ(), x = T_.R * Vec3::UnitX(), y = T_.R * Vec3::UnitY();
    if (p_.refine_nose_and_chin) out.on_geometry[2] = nose_extremum(start[2], p_.nose_search_radius_m, z, on_target[2]);
    if (p_.refine_eyes) {  // after the nose tip: the eyes are searched beside it
      std::array<Vec3, 2> eyes{};
      if (eye_pair({start[0], start[1]}, on_target[2], x, y, z, eyes, out.eye_dome_m)) {
        on_target[0] = surface_apex(eyes[0], z, p_.eye_apex_sigma_m);
        on_target[1] = surface_apex(eyes[1], z, p_.eye_apex_sigma_m);
        out.on_geometry[0] = out.on_geometry[1] = true;
        out.eye_bridge_m = std::max(0.0, front_depth(0.5 * (eyes[0] + eyes[1]), x, y, z));
      }
    }
    if (p_.refine_nose_and_chin) {
      // The profile's plane: normal to the model's x, through the point between the eyes if
      // both were found on their domes (the head's mid-sagittal plane; a nose, and a chin, can
      // lie millimetres off it: foreign scan 4's chin 5.0 -> 2.6 mm), else through the nose tip.
      // (With the eyes only projected from the model, the point between them moved the chin by
      // 2-9 mm on the 16 true foreign heads of stop 26.)
      const Vec3 xs = x, ys = y;
      Vec3 origin = on_target[2];
      if (out.on_geometry[0] && out.on_geometry[1]) origin += xs * xs.dot(0.5 * (on_target[0] + on_target[1]) - on_target[2]);
      out.on_geometry[3] = chin_on_profile(origin, xs, ys, z, on_target[3]);
      if (!out.on_geometry[3]) {
        const Vec3 mid = 0.5 * (start[0] + start[1]);
        refine(start[3], p_.chin_search_radius_m, z, &xs, mid, on_target[3]);
      }
    }
    for (std::size_t j = 0; j < 4; ++j) out.refinement_m[j] = (on_target[j] - start[j]).norm();
    // How far the shape lies from the model's training population (per mode, in sd).
    double m2 = 0.0;
    for (std::int32_t k = 0; k < m_.num_modes(); ++k) {
      const double zk = b_[k] / std::sqrt(m_.variances[k]);
      m2 += zk * zk;
      out.modes_at_limit += std::abs(zk) >= 0.999 * p_.max_b_sd;
    }
    out.shape_sd = m_.num_modes() > 0 ? std::sqrt(m2 / m_.num_modes()) : 0.0;
    out.on_registered = {start[0], start[1], start[2], start[3]};
    out.on_model = {on_model[0], on_model[1], on_model[2], on_model[3]};
    out.on_target = {on_target[0], on_target[1], on_target[2], on_target[3]};
    return out;
  }

 private:
  const ShapeModel& m_;
  const TriMesh& target_;
  const FitParams& p_;
  TriangleGrid grid_;
  std::vector<std::uint8_t> boundary_face_, boundary_vertex_;
  std::vector<Vec3> normal_;  // per target vertex (smoother than face normals on a noisy scan)
  double sqrt_metric_w_ = 0.0;
  Similarity T_;
  Eigen::VectorXd b_;
  std::vector<Pair> pairs_;
  std::vector<std::pair<std::int32_t, Vec3>> anchors_;  // model row -> where the scan says it is
  std::int32_t iterations_ = 0;
  std::vector<Fitted> fitted_;  // run(): the fitted starts, largest inlier share first
};

}  // namespace

namespace {

Status check_params(const TriMesh& target, const FitParams& params) {
  if (target.faces.empty()) return make_error(ErrorCode::kInvalidArgument, "shape model fit: the mesh has no faces");
  if (params.levels.empty() || params.initial_pitch_deg.empty() || params.initial_yaw_deg.empty() ||
      !(params.trim_keep > 0.0 && params.trim_keep <= 1.0) || !(params.noise_sigma_m > 0.0) ||
      !(params.min_max_distance_m > 0.0) || params.initial_max_distance_m < params.min_max_distance_m ||
      !(params.min_scale > 0.0 && params.min_scale <= 1.0 && params.max_scale >= 1.0) || params.starts < 1) {
    return make_error(ErrorCode::kInvalidArgument, "shape model fit: bad parameters");
  }
  return {};
}

}  // namespace

Result<std::vector<ShapeFit>> fit_shape_model_starts(const ShapeModel& model, const TriMesh& target, const FitParams& params,
                                                     const std::function<bool(const ShapeFit&)>& stop) {
  if (auto s = check_params(target, params); !s) return std::move(s).error();
  Fitter f(model, target, params);
  if (auto s = f.run(); !s) return std::move(s).error();
  std::vector<ShapeFit> out;
  out.reserve(f.fitted());
  for (std::size_t k = 0; k < f.fitted(); ++k) {
    f.use(k);
    out.push_back(f.result());
    if (stop && stop(out.back())) break;
  }
  return out;
}

// The largest inlier share's start: the first of fit_shape_model_starts, nothing more computed.
Result<ShapeFit> fit_shape_model(const ShapeModel& model, const TriMesh& target, const FitParams& params) {
  auto fits = fit_shape_model_starts(model, target, params, [](const ShapeFit&) { return true; });
  if (!fits) return std::move(fits).error();
  return std::move(fits->front());
}

}  // namespace fm::ssm
