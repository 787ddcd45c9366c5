#include "algo/stats/descriptives.h"

#include <cmath>
#include <limits>

namespace fm::stats {

Descriptives describe(const Eigen::VectorXd& x) noexcept {
  Descriptives d;
  d.n = static_cast<int>(x.size());
  if (d.n == 0) {
    d.mean = d.sd = d.min = d.max = std::numeric_limits<double>::quiet_NaN();
    return d;
  }
  d.mean = x.mean();
  d.min = x.minCoeff();
  d.max = x.maxCoeff();
  d.sd = d.n < 2 ? std::numeric_limits<double>::quiet_NaN()
                 : std::sqrt((x.array() - d.mean).square().sum() / static_cast<double>(d.n - 1));
  return d;
}

}  // namespace fm::stats
