#include "algo/stats/cfa_fit.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "algo/stats/special_functions.h"

namespace fm::stats {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

enum class Kind : std::uint8_t { kLoading, kResidual, kFactorCov };
struct Param { Kind kind; int i; int j; };  // loading: (observed i, factor j); residual: i; cov: (j=i, k=j)

struct Layout {
  int p = 0, m = 0;
  std::vector<Param> params;
};

Layout make_layout(const CfaModel& model) {
  Layout l;
  l.p = static_cast<int>(model.observed.size());
  l.m = static_cast<int>(model.factors.size());
  for (int j = 0; j < l.m; ++j) {
    const auto& ind = model.indicators[static_cast<std::size_t>(j)];
    for (std::size_t k = 1; k < ind.size(); ++k) l.params.push_back({Kind::kLoading, ind[k], j});
  }
  for (int i = 0; i < l.p; ++i) l.params.push_back({Kind::kResidual, i, i});
  for (int j = 0; j < l.m; ++j) l.params.push_back({Kind::kFactorCov, j, j});
  for (int j = 0; j < l.m; ++j)
    for (int k = j + 1; k < l.m; ++k) l.params.push_back({Kind::kFactorCov, j, k});
  return l;
}

struct Matrices {
  Eigen::MatrixXd lambda, psi, sigma;
  Eigen::VectorXd theta;
};

Matrices unpack(const CfaModel& model, const Layout& l, const Eigen::VectorXd& x) {
  Matrices mm;
  mm.lambda = Eigen::MatrixXd::Zero(l.p, l.m);
  for (int j = 0; j < l.m; ++j) mm.lambda(model.indicators[static_cast<std::size_t>(j)][0], j) = 1.0;
  mm.psi = Eigen::MatrixXd::Zero(l.m, l.m);
  mm.theta = Eigen::VectorXd::Zero(l.p);
  for (std::size_t k = 0; k < l.params.size(); ++k) {
    const Param& pr = l.params[k];
    const double v = x[static_cast<Eigen::Index>(k)];
    switch (pr.kind) {
      case Kind::kLoading: mm.lambda(pr.i, pr.j) = v; break;
      case Kind::kResidual: mm.theta[pr.i] = v; break;
      case Kind::kFactorCov: mm.psi(pr.i, pr.j) = v; mm.psi(pr.j, pr.i) = v; break;
    }
  }
  mm.sigma = mm.lambda * mm.psi * mm.lambda.transpose();
  mm.sigma.diagonal() += mm.theta;
  return mm;
}

// dSigma/dx_k for every parameter.
std::vector<Eigen::MatrixXd> sigma_derivatives(const Layout& l, const Matrices& mm) {
  std::vector<Eigen::MatrixXd> d;
  d.reserve(l.params.size());
  const Eigen::MatrixXd lp = mm.lambda * mm.psi;  // p x m
  for (const Param& pr : l.params) {
    Eigen::MatrixXd e = Eigen::MatrixXd::Zero(l.p, l.p);
    switch (pr.kind) {
      case Kind::kLoading:
        e.row(pr.i) += lp.col(pr.j).transpose();
        e.col(pr.i) += lp.col(pr.j);
        break;
      case Kind::kResidual: e(pr.i, pr.i) = 1.0; break;
      case Kind::kFactorCov:
        if (pr.i == pr.j) e = mm.lambda.col(pr.i) * mm.lambda.col(pr.i).transpose();
        else e = mm.lambda.col(pr.i) * mm.lambda.col(pr.j).transpose() +
                 mm.lambda.col(pr.j) * mm.lambda.col(pr.i).transpose();
        break;
    }
    d.push_back(std::move(e));
  }
  return d;
}

double log_det_spd(const Eigen::MatrixXd& a, bool& ok) {
  Eigen::LLT<Eigen::MatrixXd> llt(a);
  ok = llt.info() == Eigen::Success;
  if (!ok) return kNaN;
  return 2.0 * llt.matrixL().toDenseMatrix().diagonal().array().log().sum();
}

// F_ML at x, +inf when Sigma is not positive definite.
double objective(const CfaModel& model, const Layout& l, const Eigen::MatrixXd& s, double log_det_s,
                 const Eigen::VectorXd& x) {
  const Matrices mm = unpack(model, l, x);
  Eigen::LLT<Eigen::MatrixXd> llt(mm.sigma);
  if (llt.info() != Eigen::Success) return kInf;
  const Eigen::MatrixXd lo = llt.matrixL();
  if ((lo.diagonal().array() <= 0.0).any()) return kInf;
  const double log_det = 2.0 * lo.diagonal().array().log().sum();
  const double tr = llt.solve(s).trace();
  return log_det + tr - log_det_s - static_cast<double>(l.p);
}

struct Derivs {
  Eigen::VectorXd gradient;
  Eigen::MatrixXd info;   // tr(Sigma^-1 dSigma_k Sigma^-1 dSigma_l): the expected Hessian of F_ML
};

Derivs derivatives(const CfaModel& model, const Layout& l, const Eigen::MatrixXd& s, const Eigen::VectorXd& x) {
  const Matrices mm = unpack(model, l, x);
  const Eigen::MatrixXd sinv = mm.sigma.llt().solve(Eigen::MatrixXd::Identity(l.p, l.p));
  const Eigen::MatrixXd w = sinv * (mm.sigma - s) * sinv;
  const auto ds = sigma_derivatives(l, mm);
  const auto q = static_cast<Eigen::Index>(ds.size());
  Derivs d;
  d.gradient.resize(q);
  d.info.resize(q, q);
  std::vector<Eigen::MatrixXd> a(ds.size());
  for (std::size_t k = 0; k < ds.size(); ++k) {
    d.gradient[static_cast<Eigen::Index>(k)] = w.cwiseProduct(ds[k]).sum();
    a[k] = sinv * ds[k];
  }
  for (Eigen::Index k = 0; k < q; ++k)
    for (Eigen::Index j = 0; j <= k; ++j) {
      const double v = a[static_cast<std::size_t>(k)].cwiseProduct(a[static_cast<std::size_t>(j)].transpose()).sum();
      d.info(k, j) = v;
      d.info(j, k) = v;
    }
  return d;
}

Eigen::VectorXd start_values(const CfaModel& model, const Layout& l, const Eigen::MatrixXd& s) {
  Eigen::VectorXd x(static_cast<Eigen::Index>(l.params.size()));
  for (std::size_t k = 0; k < l.params.size(); ++k) {
    const Param& pr = l.params[k];
    double v = 0.0;
    switch (pr.kind) {
      case Kind::kLoading: {
        const int marker = model.indicators[static_cast<std::size_t>(pr.j)][0];
        v = s(pr.i, marker) / (0.5 * s(marker, marker));
        break;
      }
      case Kind::kResidual: v = 0.5 * s(pr.i, pr.i); break;
      case Kind::kFactorCov: {
        const int mi = model.indicators[static_cast<std::size_t>(pr.i)][0];
        v = pr.i == pr.j ? 0.5 * s(mi, mi) : 0.0;
        break;
      }
    }
    x[static_cast<Eigen::Index>(k)] = v;
  }
  return x;
}

double rmsea_of(double chi2, double df, double n) {
  if (!(df > 0.0)) return 0.0;
  return std::sqrt(std::max((chi2 / n) / df - 1.0 / n, 0.0));
}

// lavaan's lav_fit_rmsea_ci: roots of pchisq(X2, df, ncp) = 0.95 / 0.05 by uniroot.
void rmsea_ci(double chi2, double df, double n, double& lo, double& hi) {
  lo = hi = 0.0;
  if (df < 1.0) return;
  auto lower_fn = [&](double lam) { return noncentral_chisq_cdf(chi2, df, lam) - 0.95; };
  auto upper_fn = [&](double lam) { return noncentral_chisq_cdf(chi2, df, lam) - 0.05; };
  if (!(lower_fn(0.0) < 0.0)) lo = std::sqrt(r_uniroot(lower_fn, 0.0, chi2) / (n * df));
  const double n_rmsea = std::max(n, chi2 * 4.0);
  if (!(upper_fn(n_rmsea) > 0.0 || upper_fn(0.0) < 0.0)) hi = std::sqrt(r_uniroot(upper_fn, 0.0, n_rmsea) / (n * df));
}

CfaEstimate estimate(double est, double se, double std_all) {
  CfaEstimate e;
  e.est = est;
  e.se = se;
  e.z = est / se;
  e.p = 2.0 * normal_sf(std::fabs(e.z));
  e.std_all = std_all;
  return e;
}

}  // namespace

Result<CfaFit> fit_cfa(const CfaModel& model, const Eigen::MatrixXd& data, const CfaOptions& opt) {
  const Layout l = make_layout(model);
  const auto nrow = data.rows();
  const double n = static_cast<double>(nrow);
  const int q = static_cast<int>(l.params.size());
  const int moments = l.p * (l.p + 1) / 2;
  if (data.cols() != l.p) return make_error(ErrorCode::kInvalidArgument, "cfa: data columns do not match the model");
  if (moments - q < 0) {
    return make_error(ErrorCode::kInvalidArgument,
                      "cfa: model not identified: " + std::to_string(q) + " free parameters but only " +
                          std::to_string(moments) + " sample moments (df = " + std::to_string(moments - q) + ")");
  }
  if (nrow <= l.p) {
    return make_error(ErrorCode::kInvalidArgument, "cfa: " + std::to_string(nrow) + " complete rows for " +
                                                       std::to_string(l.p) + " observed variables; need more rows than variables");
  }
  CfaFit fit;
  fit.n = static_cast<int>(nrow);
  fit.num_free = q;
  fit.df = moments - q;
  fit.means = data.colwise().mean().transpose();
  const Eigen::MatrixXd centred = data.rowwise() - fit.means.transpose();
  const Eigen::MatrixXd s = centred.transpose() * centred / n;
  bool ok = false;
  const double log_det_s = log_det_spd(s, ok);
  const Eigen::VectorXd sd = s.diagonal().cwiseSqrt();
  const Eigen::MatrixXd corr = sd.cwiseInverse().asDiagonal() * s * sd.cwiseInverse().asDiagonal();
  const double min_eig = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(corr, Eigen::EigenvaluesOnly).eigenvalues()[0];
  if (!ok || !(min_eig > 1e-10)) {
    return make_error(ErrorCode::kNumerical, "cfa: the sample covariance matrix of the model variables is singular "
                                             "(a variable is constant or a linear combination of others)");
  }

  Eigen::VectorXd x = start_values(model, l, s);
  double f = objective(model, l, s, log_det_s, x);
  bool converged = false;
  int it = 0;
  for (; it < opt.max_iterations; ++it) {
    const Derivs d = derivatives(model, l, s, x);
    if (d.gradient.cwiseAbs().maxCoeff() < opt.gradient_tol) { converged = true; break; }
    const Eigen::LDLT<Eigen::MatrixXd> ldlt(d.info);
    const Eigen::VectorXd step = ldlt.solve(d.gradient);
    double t = 1.0, f_new = kInf;
    Eigen::VectorXd x_new;
    for (int h = 0; h < 60; ++h, t *= 0.5) {
      x_new = x - t * step;
      f_new = objective(model, l, s, log_det_s, x_new);
      if (f_new <= f) break;
    }
    if (!(f_new <= f)) {  // no descent left: at the optimum to machine precision, or stuck
      converged = d.gradient.cwiseAbs().maxCoeff() < 1e-7;
      break;
    }
    const bool tiny = (x_new - x).cwiseAbs().maxCoeff() < 1e-15 * std::max(1.0, x.cwiseAbs().maxCoeff());
    x = x_new;
    f = f_new;
    if (tiny && d.gradient.cwiseAbs().maxCoeff() < 1e-7) { converged = true; break; }
  }
  fit.iterations = it;
  if (!converged) {
    return make_error(ErrorCode::kNumerical, "cfa: the ML fit did not converge in " + std::to_string(it) +
                                                 " iterations (model may be misspecified or not identified)");
  }
  const Derivs d = derivatives(model, l, s, x);
  const Eigen::VectorXd dinv = d.info.diagonal().cwiseSqrt().cwiseInverse();
  const Eigen::MatrixXd scaled = dinv.asDiagonal() * d.info * dinv.asDiagonal();
  const Eigen::VectorXd ev = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(scaled, Eigen::EigenvaluesOnly).eigenvalues();
  if (!(ev[0] > 1e-9 * ev[ev.size() - 1])) {
    return make_error(ErrorCode::kInvalidArgument, "cfa: model not identified: the information matrix is singular "
                                                   "(e.g. a factor with a single indicator)");
  }
  const Eigen::MatrixXd vcov = (0.5 * n * d.info).inverse();

  const Matrices mm = unpack(model, l, x);
  fit.lambda = mm.lambda; fit.psi = mm.psi; fit.theta = mm.theta; fit.sigma = mm.sigma;
  fit.fmin = 0.5 * f;
  fit.chi2 = n * f;
  const double df = static_cast<double>(fit.df);
  fit.p_value = fit.df > 0 ? chisq_sf(fit.chi2, df) : kNaN;
  fit.baseline_chi2 = n * (s.diagonal().array().log().sum() - log_det_s);
  fit.baseline_df = static_cast<double>(l.p * (l.p - 1) / 2);
  const double t1 = std::max(fit.chi2 - df, 0.0);
  const double t2 = std::max({fit.chi2 - df, fit.baseline_chi2 - fit.baseline_df, 0.0});
  fit.cfi = (t1 == 0.0 && t2 == 0.0) ? 1.0 : 1.0 - t1 / t2;
  if (fit.df > 0) {
    const double a = fit.baseline_chi2 / fit.baseline_df - fit.chi2 / df;
    const double b = fit.baseline_chi2 / fit.baseline_df - 1.0;
    fit.tli = (a < 0.0 && b < 0.0) ? 1.0 : a / b;
  } else {
    fit.tli = 1.0;
  }
  fit.rmsea = rmsea_of(fit.chi2, df, n);
  rmsea_ci(fit.chi2, df, n, fit.rmsea_ci_low, fit.rmsea_ci_high);
  const Eigen::MatrixXd resid = sd.cwiseInverse().asDiagonal() * (s - mm.sigma) * sd.cwiseInverse().asDiagonal();
  double ss = 0.0;
  for (int i = 0; i < l.p; ++i)
    for (int j = 0; j <= i; ++j) ss += resid(i, j) * resid(i, j);
  fit.srmr = std::sqrt(ss / static_cast<double>(moments));

  // Estimates with SEs and std.all.
  std::vector<double> se(static_cast<std::size_t>(q));
  for (int k = 0; k < q; ++k) se[static_cast<std::size_t>(k)] = std::sqrt(vcov(k, k));
  const Eigen::VectorXd sig_sd = mm.sigma.diagonal().cwiseSqrt();
  fit.loadings.resize(static_cast<std::size_t>(l.m));
  for (int j = 0; j < l.m; ++j) {
    const auto& ind = model.indicators[static_cast<std::size_t>(j)];
    for (int i : ind) {
      const double std_all = mm.lambda(i, j) * std::sqrt(mm.psi(j, j)) / sig_sd[i];
      CfaEstimate e{1.0, 0.0, kNaN, kNaN, std_all, false};
      fit.loadings[static_cast<std::size_t>(j)].push_back(e);
    }
  }
  fit.residual_variances.resize(static_cast<std::size_t>(l.p));
  fit.factor_covariances.assign(static_cast<std::size_t>(l.m), std::vector<CfaEstimate>(static_cast<std::size_t>(l.m)));
  for (int k = 0; k < q; ++k) {
    const Param& pr = l.params[static_cast<std::size_t>(k)];
    const double v = x[k], e_se = se[static_cast<std::size_t>(k)];
    switch (pr.kind) {
      case Kind::kLoading: {
        const auto& ind = model.indicators[static_cast<std::size_t>(pr.j)];
        const auto pos = static_cast<std::size_t>(std::find(ind.begin(), ind.end(), pr.i) - ind.begin());
        auto& slot = fit.loadings[static_cast<std::size_t>(pr.j)][pos];
        slot = estimate(v, e_se, slot.std_all);
        break;
      }
      case Kind::kResidual:
        fit.residual_variances[static_cast<std::size_t>(pr.i)] = estimate(v, e_se, v / mm.sigma(pr.i, pr.i));
        if (v < 0.0) {
          fit.heywood = true;
          fit.warnings.push_back("Heywood case: the residual variance of " + model.observed[static_cast<std::size_t>(pr.i)] +
                                 " is negative (" + std::to_string(v) + ")");
        }
        break;
      case Kind::kFactorCov: {
        const double std_all = v / std::sqrt(mm.psi(pr.i, pr.i) * mm.psi(pr.j, pr.j));
        const CfaEstimate e = estimate(v, e_se, std_all);
        fit.factor_covariances[static_cast<std::size_t>(pr.i)][static_cast<std::size_t>(pr.j)] = e;
        fit.factor_covariances[static_cast<std::size_t>(pr.j)][static_cast<std::size_t>(pr.i)] = e;
        break;
      }
    }
  }
  Eigen::LLT<Eigen::MatrixXd> psi_llt(mm.psi);
  if (psi_llt.info() != Eigen::Success) {
    fit.psi_not_positive_definite = true;
    fit.warnings.push_back("the covariance matrix of the factors is not positive definite (a factor variance is "
                           "negative or a factor correlation exceeds 1)");
  }
  return fit;
}

Eigen::MatrixXd cfa_factor_scores(const CfaFit& fit, const Eigen::MatrixXd& data) {
  const Eigen::MatrixXd centred = data.rowwise() - fit.means.transpose();
  const Eigen::MatrixXd b = fit.sigma.llt().solve(fit.lambda * fit.psi);  // Sigma^-1 Lambda Psi, p x m
  return centred * b;
}

}  // namespace fm::stats
