// One-sample Kolmogorov-Smirnov test of normality against N(mean, sd), sd on n - 1, as
// R's ks.test(x, "pnorm", mean(x), sd(x)) and nortest::lillie.test(x):
//  p_exact       1 - pkolmogorov2x(D, n): Marsaglia, Tsang & Wang (2003), as R's C code
//                (R uses it by default for n < 100 without ties); NaN if n * D is too large
//                for the matrix method (matrix side > 1000).
//  p_asymptotic  1 - K(sqrt(n) D), the full Kolmogorov series.
//  p_lilliefors  Dallal-Wilkinson (1986) approximation with Stephens' modification for
//                p > 0.1, as nortest::lillie.test (NaN for n < 5).
// The two Kolmogorov p-values ignore that mean and sd were estimated; Lilliefors' does not.
#pragma once

#include <Eigen/Core>

#include "algo/core/result.h"

namespace fm::stats {

struct KsNormalResult {
  int n = 0;
  double d = 0.0;
  double p_exact = 0.0, p_asymptotic = 0.0, p_lilliefors = 0.0;
  bool ties = false;   // R warns that ties should not be present
};

// kInvalidArgument for n < 3 or a constant sample.
Result<KsNormalResult> ks_normal(const Eigen::VectorXd& x);

// P(D_n < d) for the two-sided statistic (Marsaglia-Tsang-Wang); NaN if the matrix would be too big.
double kolmogorov_cdf_exact(double d, int n);
// 1 - K(x), K(x) = sum_k (-1)^k exp(-2 k^2 x^2): the limiting distribution of sqrt(n) D_n.
double kolmogorov_sf_asymptotic(double x) noexcept;
// nortest's p-value for the Lilliefors statistic.
double lilliefors_p(double d, int n) noexcept;

}  // namespace fm::stats
