// Distribution functions for the study statistics (DESIGN.md "Statistics"), written to agree
// with R's pnorm/qnorm/pt/pf/qf/pchisq to about 1e-12 relative over the ranges the study uses.
// Pure, deterministic, no allocation. Degrees of freedom may be non-integer.
#pragma once

#include <cmath>

namespace fm::stats {

double normal_cdf(double x) noexcept;        // P(Z <= x)
double normal_sf(double x) noexcept;         // P(Z > x), accurate in the far tail
double normal_quantile(double p) noexcept;   // Wichura AS 241 + one Newton step; p in (0,1)

// Regularized incomplete beta I_x(a, b). Pass y = 1 - x computed without cancellation.
double inc_beta(double a, double b, double x, double y) noexcept;
double inc_beta_c(double a, double b, double x, double y) noexcept;  // 1 - I_x(a, b)

double gamma_p(double a, double x) noexcept;   // regularized lower incomplete gamma
double gamma_q(double a, double x) noexcept;   // 1 - gamma_p

double t_cdf(double t, double df) noexcept;
double t_sf_two_sided(double t, double df) noexcept;  // P(|T| >= |t|)
double f_cdf(double f, double df1, double df2) noexcept;
double f_sf(double f, double df1, double df2) noexcept;
double f_quantile(double p, double df1, double df2) noexcept;
double chisq_cdf(double x, double df) noexcept;
double chisq_sf(double x, double df) noexcept;
double noncentral_chisq_cdf(double x, double df, double ncp) noexcept;

// R's uniroot(): Brent's zeroin exactly as R_zeroin2 (src/library/stats/src/zeroin.c), so that
// roots found with R's default tolerance (.Machine$double.eps^0.25) match R's digit for digit.
// Pre: f(lower) and f(upper) have opposite signs (or one is zero).
template <typename F>
double r_uniroot(F&& f, double lower, double upper, double tol = 1.220703125e-4, int max_iter = 1000) {
  constexpr double kEps = 2.220446049250313e-16;
  double a = lower, b = upper, fa = f(a), fb = f(b);
  double c = a, fc = fa;
  if (fa == 0.0) return a;
  if (fb == 0.0) return b;
  int maxit = max_iter + 1;
  while (maxit--) {
    const double prev_step = b - a;
    if (std::fabs(fc) < std::fabs(fb)) {
      a = b; b = c; c = a;
      fa = fb; fb = fc; fc = fa;
    }
    const double tol_act = 2.0 * kEps * std::fabs(b) + tol / 2.0;
    double new_step = (c - b) / 2.0;
    if (std::fabs(new_step) <= tol_act || fb == 0.0) return b;
    if (std::fabs(prev_step) >= tol_act && std::fabs(fa) > std::fabs(fb)) {
      double p, q;
      const double cb = c - b;
      if (a == c) {
        const double t1 = fb / fa;
        p = cb * t1;
        q = 1.0 - t1;
      } else {
        q = fa / fc;
        const double t1 = fb / fc, t2 = fb / fa;
        p = t2 * (cb * q * (q - t1) - (b - a) * (t1 - 1.0));
        q = (q - 1.0) * (t1 - 1.0) * (t2 - 1.0);
      }
      if (p > 0.0) q = -q; else p = -p;
      if (p < (0.75 * cb * q - std::fabs(tol_act * q) / 2.0) && p < std::fabs(prev_step * q / 2.0)) {
        new_step = p / q;
      }
    }
    if (std::fabs(new_step) < tol_act) new_step = new_step > 0.0 ? tol_act : -tol_act;
    a = b; fa = fb;
    b += new_step; fb = f(b);
    if ((fb > 0.0 && fc > 0.0) || (fb < 0.0 && fc < 0.0)) { c = a; fc = fa; }
  }
  return b;
}

}  // namespace fm::stats
