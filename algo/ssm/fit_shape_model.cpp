#include "algo/ssm/fit_shape_model.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>
#include <string>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>

#include "algo/surface/triangle_grid.h"

namespace fm::ssm {
namespace {

struct Pair {
  std::int32_t point = 0;  // model surface point
  Vec3 target = Vec3::Zero();
  Vec3 normal = Vec3::Zero();
  double distance = 0.0;
};

class Fitter {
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
  }

  double rms() const {
    double s = 0.0;
    for (const Pair& q : pairs_) s += q.distance * q.distance;
    return pairs_.empty() ? 0.0 : std::sqrt(s / static_cast<double>(pairs_.size()));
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
      for (int c = 0; c < 7; ++c) MJ.col(c) = metric_sqrt(n, J.col(c));
      const Vec3 r = metric_sqrt(n, x[k] - pairs_[k].target);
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
    const double ds = 1.0 + std::clamp(d[6], -0.2, 0.2);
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
      for (Eigen::Index c = 0; c < K; ++c) MJ.col(c) = metric_sqrt(q.normal, J.col(c));
      // Residual with the modes beyond K kept as they are: e = c - T(mean + W_rest b_rest).
      Vec3 y = m_.mean.segment<3>(r);
      if (has_rest) y += m_.modes.middleRows(r, 3) * b_rest;
      const Vec3 base = T_.apply(y);
      const Vec3 e = metric_sqrt(q.normal, q.target - base);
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

  std::size_t count_within(double d) const {
    return static_cast<std::size_t>(std::count_if(pairs_.begin(), pairs_.end(), [d](const Pair& q) { return q.distance < d; }));
  }

  Status initial_pose() {
    const auto pts = subset(p_.initial_points);
    const Vec3 nose = m_.point(m_.num_surface_points + 2, b_);
    std::size_t best_count = 0;
    double best_rms = 0.0;
    bool found = false;
    Similarity best;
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
        const std::size_t c = count_within(0.003);
        const double r = rms();
        if (!found || c > best_count || (c == best_count && r < best_rms)) {
          found = true;
          best_count = c;
          best_rms = r;
          best = T_;
        }
      }
    }
    if (!found) return make_error(ErrorCode::kNumerical, "shape model fit: no initial pose puts the model near the mesh");
    T_ = best;
    return {};
  }

  Status run() {
    if (auto s = initial_pose(); !s) return s;
    double max_d = std::clamp(3.0 * 0.003, p_.min_max_distance_m, p_.initial_max_distance_m);
    for (const FitLevel& level : p_.levels) {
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

  ShapeFit result() {
    ShapeFit out;
    const auto all = subset(0);
    match(all, p_.inlier_distance_m, false);
    out.inlier_share = static_cast<double>(pairs_.size()) / static_cast<double>(all.size());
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
    for (std::size_t j = 0; j < 4; ++j) {
      on_model[j] = T_.apply(lm[j]);
      ClosestPoint cp;
      out.projected[j] = grid_.closest_point(on_model[j], p_.landmark_max_projection_m, cp);  // model landmark -> surface
      on_target[j] = out.projected[j] ? cp.position : on_model[j];
      out.projection_distance_m[j] = (on_target[j] - on_model[j]).norm();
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
    if (p_.refine_nose_and_chin) {
      const Vec3 z = T_.R * Vec3::UnitZ(), x = T_.R * Vec3::UnitX();
      const Vec3 mid = 0.5 * (on_model[0] + on_model[1]);
      refine(on_model[2], p_.nose_search_radius_m, z, nullptr, mid, on_target[2]);

      refine(on_model[3], p_.chin_search_radius_m, z, &x, mid, on_target[3]);
    }
    out.on_model = {on_model[0], on_model[1], on_model[2], on_model[3]};
    out.on_target = {on_target[0], on_target[1], on_target[2], on_target[3]};
    return out;
  }

 private:
  const ShapeModel& m_;
  const TriMesh& target_;
  const FitParams& p_;
  TriangleGrid grid_;
  std::vector<std::uint8_t> boundary_face_;
  std::vector<Vec3> normal_;  // per target vertex (smoother than face normals on a noisy scan)
  double sqrt_metric_w_ = 0.0;
  Similarity T_;
  Eigen::VectorXd b_;
  std::vector<Pair> pairs_;
  std::int32_t iterations_ = 0;
};

}  // namespace

Result<ShapeFit> fit_shape_model(const ShapeModel& model, const TriMesh& target, const FitParams& params) {
  if (target.faces.empty()) return make_error(ErrorCode::kInvalidArgument, "shape model fit: the mesh has no faces");
  if (params.levels.empty() || params.initial_pitch_deg.empty() || params.initial_yaw_deg.empty() ||
      !(params.trim_keep > 0.0 && params.trim_keep <= 1.0) || !(params.noise_sigma_m > 0.0) ||
      !(params.min_max_distance_m > 0.0) || params.initial_max_distance_m < params.min_max_distance_m) {
    return make_error(ErrorCode::kInvalidArgument, "shape model fit: bad parameters");
  }
  Fitter f(model, target, params);
  if (auto s = f.run(); !s) return std::move(s).error();
  return f.result();
}

}  // namespace fm::ssm
