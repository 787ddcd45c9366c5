// Pearson and Spearman correlation with two-sided p-values, as R's cor.test.
//  Pearson: t = r sqrt((n-2)/(1-r^2)) on n-2 df; 95% CI by Fisher z (n > 3, else NaN).
//  Spearman: rho = Pearson r of mid-ranks; p from the same t approximation, which is what
//  cor.test(method = "spearman") reports with exact = FALSE or with ties. (Without ties and
//  n < 1290 R's default uses the AS 89 Edgeworth series instead; see RankCorrelation::note.)
#pragma once

#include <Eigen/Core>

#include "algo/core/result.h"

namespace fm::stats {

struct Correlation {
  int n = 0;
  double r = 0.0, t = 0.0, df = 0.0, p = 0.0;
  double ci_low = 0.0, ci_high = 0.0;  // 95%
};

struct RankCorrelation {
  int n = 0;
  double rho = 0.0, t = 0.0, p = 0.0;
  bool ties = false;
};

// Pre: x.size() == y.size(). kInvalidArgument when n < 3 or either sample is constant.
Result<Correlation> pearson(const Eigen::VectorXd& x, const Eigen::VectorXd& y);
Result<RankCorrelation> spearman(const Eigen::VectorXd& x, const Eigen::VectorXd& y);

// Mid-ranks (1-based; ties share their average rank), as R's rank(ties.method = "average").
Eigen::VectorXd average_ranks(const Eigen::VectorXd& x);

}  // namespace fm::stats
