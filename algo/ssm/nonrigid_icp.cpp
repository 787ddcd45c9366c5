#include "algo/ssm/nonrigid_icp.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>

namespace fm::ssm {

std::vector<std::array<std::int32_t, 2>> knn_edges(std::span<const Vec3> nodes, std::int32_t num_data, std::int32_t k) {
  std::vector<std::array<std::int32_t, 2>> edges;
  const auto n = static_cast<std::int32_t>(nodes.size());
  std::vector<std::pair<double, std::int32_t>> d;
  for (std::int32_t i = 0; i < n; ++i) {
    d.clear();
    for (std::int32_t j = 0; j < num_data; ++j) {
      if (j != i) d.emplace_back((nodes[ix(i)] - nodes[ix(j)]).squaredNorm(), j);
    }
    const auto kk = std::min<std::size_t>(static_cast<std::size_t>(std::max(k, 0)), d.size());
    std::partial_sort(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(kk), d.end());
    for (std::size_t q = 0; q < kk; ++q) edges.push_back({std::min(i, d[q].second), std::max(i, d[q].second)});
  }
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  return edges;
}

Result<NonrigidResult> nonrigid_icp(std::span<const Vec3> nodes, std::span<const Vec3> normals, std::int32_t num_data,
                                    std::span<const std::array<std::int32_t, 2>> edges, const TargetSurface& target,
                                    const NonrigidParams& p) {
  const auto n = static_cast<std::int32_t>(nodes.size());
  if (num_data < 30 || num_data > n || normals.size() != static_cast<std::size_t>(num_data) || p.stiffness.empty() ||
      p.iterations_per_stage < 1 || !(p.max_distance_m > 0.0)) {
    return make_error(ErrorCode::kInvalidArgument, "non-rigid fit: bad input or parameters");
  }
  for (const auto& e : edges) {
    if (e[0] < 0 || e[1] >= n || e[0] >= e[1]) return make_error(ErrorCode::kInvalidArgument, "non-rigid fit: bad edge");
  }
  const double cos_max = std::cos(p.max_normal_angle_deg * std::numbers::pi / 180.0);
  using Sparse = Eigen::SparseMatrix<double>;
  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(static_cast<std::size_t>(n) + 4 * edges.size());
  Eigen::SimplicialLDLT<Sparse> solver;
  bool analysed = false;
  Eigen::MatrixXd d = Eigen::MatrixXd::Zero(n, 3), rhs(n, 3);
  std::vector<double> w(static_cast<std::size_t>(n), 0.0);
  NonrigidResult out;
  auto current = [&](std::int32_t i) { return Vec3(nodes[ix(i)] + d.row(i).transpose()); };
  for (const double alpha : p.stiffness) {
    for (std::int32_t it = 0; it < p.iterations_per_stage; ++it) {
      rhs.setZero();
      std::int32_t pairs = 0;
      for (std::int32_t i = 0; i < num_data; ++i) {
        w[ix(i)] = 0.0;
        Correspondence c;
        if (!target.closest(current(i), p.max_distance_m, c)) continue;
        if (c.normal.dot(normals[ix(i)]) < cos_max) continue;
        w[ix(i)] = 1.0;
        rhs.row(i) = (c.point - nodes[ix(i)]).transpose();
        ++pairs;
      }
      if (pairs < 30) {
        return make_error(ErrorCode::kNumerical, "non-rigid fit: only " + std::to_string(pairs) + " template points found the mesh");
      }
      trip.clear();
      const double eps = 1e-6 * alpha + 1e-9;
      for (std::int32_t i = 0; i < n; ++i) trip.emplace_back(i, i, w[ix(i)] + eps);
      for (const auto& e : edges) {
        trip.emplace_back(e[0], e[0], alpha);
        trip.emplace_back(e[1], e[1], alpha);
        trip.emplace_back(e[0], e[1], -alpha);
        trip.emplace_back(e[1], e[0], -alpha);
      }
      Sparse A(n, n);
      A.setFromTriplets(trip.begin(), trip.end());
      if (!analysed) {
        solver.analyzePattern(A);  // the pattern is the same at every solve
        analysed = true;
      }
      solver.factorize(A);
      if (solver.info() != Eigen::Success) return make_error(ErrorCode::kNumerical, "non-rigid fit: factorisation failed");
      for (std::int32_t i = 0; i < num_data; ++i) rhs.row(i) *= w[ix(i)];
      d = solver.solve(rhs);
      if (!d.allFinite()) return make_error(ErrorCode::kNumerical, "non-rigid fit: the solve diverged");
      ++out.solves;
    }
  }
  // Final pairs: residual, inliers.
  out.nodes.resize(static_cast<std::size_t>(n));
  for (std::int32_t i = 0; i < n; ++i) out.nodes[ix(i)] = current(i);
  out.inlier.assign(static_cast<std::size_t>(num_data), 0);
  out.distance_m.assign(static_cast<std::size_t>(num_data), std::numeric_limits<double>::infinity());
  double s2 = 0.0;
  std::int32_t pairs = 0, inliers = 0;
  for (std::int32_t i = 0; i < num_data; ++i) {
    Correspondence c;
    if (!target.closest(out.nodes[ix(i)], p.max_distance_m, c) || c.normal.dot(normals[ix(i)]) < cos_max) continue;
    const double dist = (c.point - out.nodes[ix(i)]).norm();
    out.distance_m[ix(i)] = dist;
    s2 += dist * dist;
    ++pairs;
    if (dist < p.inlier_distance_m) {
      out.inlier[ix(i)] = 1;
      ++inliers;
    }
  }
  out.rms_m = pairs > 0 ? std::sqrt(s2 / pairs) : 0.0;
  out.inlier_share = static_cast<double>(inliers) / num_data;
  return out;
}

}  // namespace fm::ssm
