// n, mean, sd (divisor n - 1, as R's sd), min and max of one sample.
#pragma once

#include <Eigen/Core>

namespace fm::stats {

struct Descriptives {
  int n = 0;
  double mean = 0.0, sd = 0.0, min = 0.0, max = 0.0;  // sd is NaN for n < 2
};

Descriptives describe(const Eigen::VectorXd& x) noexcept;

}  // namespace fm::stats
