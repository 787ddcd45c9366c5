// Shapiro-Wilk W and its p-value by Royston's (1995) algorithm AS R94, as R's swilk.c /
// shapiro.test (3 <= n <= 5000; exact p for n = 3).
#pragma once

#include <Eigen/Core>

#include "algo/core/result.h"

namespace fm::stats {

struct ShapiroWilkResult {
  int n = 0;
  double w = 0.0, p = 0.0;
};

// kInvalidArgument unless 3 <= n <= 5000 and the range is positive.
Result<ShapiroWilkResult> shapiro_wilk(const Eigen::VectorXd& x);

}  // namespace fm::stats
