#include "algo/stats/correlation.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>
#include <vector>

#include "algo/core/assert.h"
#include "algo/stats/special_functions.h"

namespace fm::stats {
namespace {

Result<double> pearson_r(const Eigen::VectorXd& x, const Eigen::VectorXd& y) {
  FM_ASSERT(x.size() == y.size(), "correlation: samples of different length");
  if (x.size() < 3) {
    return make_error(ErrorCode::kInvalidArgument,
                      "correlation needs at least 3 complete pairs, got " + std::to_string(x.size()));
  }
  const Eigen::ArrayXd dx = x.array() - x.mean(), dy = y.array() - y.mean();
  const double sxx = dx.square().sum(), syy = dy.square().sum();
  if (!(sxx > 0.0) || !(syy > 0.0)) {
    return make_error(ErrorCode::kInvalidArgument, "correlation undefined: a sample is constant");
  }
  return std::clamp((dx * dy).sum() / std::sqrt(sxx * syy), -1.0, 1.0);
}

double t_of_r(double r, double df) { return r * std::sqrt(df / (1.0 - r * r)); }

}  // namespace

Eigen::VectorXd average_ranks(const Eigen::VectorXd& x) {
  const auto n = static_cast<std::size_t>(x.size());
  std::vector<Eigen::Index> order(n);
  std::iota(order.begin(), order.end(), Eigen::Index{0});
  std::stable_sort(order.begin(), order.end(), [&x](Eigen::Index a, Eigen::Index b) { return x[a] < x[b]; });
  Eigen::VectorXd ranks(x.size());
  std::size_t i = 0;
  while (i < n) {
    std::size_t j = i;
    while (j + 1 < n && x[order[j + 1]] == x[order[i]]) ++j;
    const double mid = 0.5 * (static_cast<double>(i) + static_cast<double>(j)) + 1.0;
    for (std::size_t k = i; k <= j; ++k) ranks[order[k]] = mid;
    i = j + 1;
  }
  return ranks;
}

Result<Correlation> pearson(const Eigen::VectorXd& x, const Eigen::VectorXd& y) {
  auto r = pearson_r(x, y);
  if (!r) return std::move(r).error();
  Correlation c;
  c.n = static_cast<int>(x.size());
  c.r = *r;
  c.df = static_cast<double>(c.n - 2);
  c.t = t_of_r(c.r, c.df);
  c.p = std::abs(c.r) >= 1.0 ? 0.0 : t_sf_two_sided(c.t, c.df);
  if (c.n > 3) {
    const double z = std::atanh(c.r), half = normal_quantile(0.975) / std::sqrt(static_cast<double>(c.n - 3));
    c.ci_low = std::tanh(z - half);
    c.ci_high = std::tanh(z + half);
  } else {
    c.ci_low = c.ci_high = std::nan("");
  }
  return c;
}

Result<RankCorrelation> spearman(const Eigen::VectorXd& x, const Eigen::VectorXd& y) {
  const Eigen::VectorXd rx = average_ranks(x), ry = average_ranks(y);
  auto r = pearson_r(rx, ry);
  if (!r) return std::move(r).error();
  RankCorrelation c;
  c.n = static_cast<int>(x.size());
  c.rho = *r;
  const double df = static_cast<double>(c.n - 2);
  c.t = t_of_r(c.rho, df);
  c.p = std::abs(c.rho) >= 1.0 ? 0.0 : std::min(1.0, t_sf_two_sided(c.t, df));
  auto has_ties = [](const Eigen::VectorXd& v) {
    std::vector<double> s(v.data(), v.data() + v.size());
    std::sort(s.begin(), s.end());
    return std::adjacent_find(s.begin(), s.end()) != s.end();
  };
  c.ties = has_ties(x) || has_ties(y);
  return c;
}

}  // namespace fm::stats
