// Confirmatory factor analysis by maximum likelihood with lavaan 0.6's cfa() defaults:
// sample covariance with divisor N, F_ML = log|Sigma| + tr(S Sigma^-1) - log|S| - p,
// chi-square = N F_ML, marker-variable identification (first loading of each factor = 1),
// correlated factors, no mean structure, standard errors from the expected information (N
// convention), CFI/TLI against the independence model, RMSEA with its 90% CI (lavaan's root
// search, R's uniroot), Bentler's SRMR, std.all, and regression factor scores.
// Fit by Fisher scoring with step halving from deterministic starting values. Deterministic.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "algo/core/result.h"
#include "algo/stats/cfa_syntax.h"

namespace fm::stats {

struct CfaOptions {
  int max_iterations = 10000;
  double gradient_tol = 1e-12;   // on max |dF/dtheta|
};

struct CfaEstimate {
  double est = 0.0, se = 0.0, z = 0.0, p = 0.0, std_all = 0.0;  // fixed parameters: se 0, z and p NaN
  bool free = true;
};

struct CfaFit {
  int n = 0;                    // rows used (complete on every model variable)
  int num_free = 0, df = 0;
  int iterations = 0;
  double fmin = 0.0;            // lavaan's fmin = F_ML / 2
  double chi2 = 0.0, p_value = 0.0;
  double baseline_chi2 = 0.0, baseline_df = 0.0;
  double cfi = 0.0, tli = 0.0, rmsea = 0.0, rmsea_ci_low = 0.0, rmsea_ci_high = 0.0, srmr = 0.0;
  Eigen::MatrixXd lambda, psi, sigma;   // p x m, m x m, p x p (model-implied)
  Eigen::VectorXd theta, means;         // residual variances, sample means (p)
  std::vector<std::vector<CfaEstimate>> loadings;            // [factor][k] for model.indicators[factor][k]
  std::vector<CfaEstimate> residual_variances;                // [observed]
  std::vector<std::vector<CfaEstimate>> factor_covariances;   // [j][k], symmetric, j == k variances
  bool heywood = false;               // a negative residual variance
  bool psi_not_positive_definite = false;
  std::vector<std::string> warnings;  // one line each
};

// data: n rows x model.observed.size() columns in model.observed order, complete.
// Errors: kInvalidArgument (too few rows, negative df, not identified), kNumerical (singular
// sample covariance, no convergence).
Result<CfaFit> fit_cfa(const CfaModel& model, const Eigen::MatrixXd& data, const CfaOptions& options = {});

// Regression (Thurstone) scores f = Psi Lambda' Sigma^-1 (x - mean) for each row of data.
Eigen::MatrixXd cfa_factor_scores(const CfaFit& fit, const Eigen::MatrixXd& data);

}  // namespace fm::stats
