#include "algo/stats/special_functions.h"

#include <algorithm>
#include <limits>

namespace fm::stats {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kTiny = 1e-300;
constexpr double kEps = 1e-16;

double log_beta(double a, double b) noexcept { return std::lgamma(a) + std::lgamma(b) - std::lgamma(a + b); }

// Continued fraction for I_x(a,b) (modified Lentz), valid and fast for x < (a+1)/(a+b+2).
double beta_cf(double a, double b, double x) noexcept {
  const double qab = a + b, qap = a + 1.0, qam = a - 1.0;
  double c = 1.0, d = 1.0 - qab * x / qap;
  if (std::fabs(d) < kTiny) d = kTiny;
  d = 1.0 / d;
  double h = d;
  for (int m = 1; m <= 100000; ++m) {
    const double md = static_cast<double>(m), m2 = 2.0 * md;
    double aa = md * (b - md) * x / ((qam + m2) * (a + m2));
    d = 1.0 + aa * d; if (std::fabs(d) < kTiny) d = kTiny;
    c = 1.0 + aa / c; if (std::fabs(c) < kTiny) c = kTiny;
    d = 1.0 / d; h *= d * c;
    aa = -(a + md) * (qab + md) * x / ((a + m2) * (qap + m2));
    d = 1.0 + aa * d; if (std::fabs(d) < kTiny) d = kTiny;
    c = 1.0 + aa / c; if (std::fabs(c) < kTiny) c = kTiny;
    d = 1.0 / d;
    const double del = d * c;
    h *= del;
    if (std::fabs(del - 1.0) < kEps) break;
  }
  return h;
}

// x^a y^b / (a B(a,b)) * cf, the directly computed tail.
double beta_tail(double a, double b, double x, double y) noexcept {
  const double front = std::exp(a * std::log(x) + b * std::log(y) - log_beta(a, b)) / a;
  return front * beta_cf(a, b, x);
}

double gamma_series(double a, double x) noexcept {
  double ap = a, sum = 1.0 / a, del = sum;
  for (int n = 0; n < 100000; ++n) {
    ap += 1.0; del *= x / ap; sum += del;
    if (std::fabs(del) < std::fabs(sum) * kEps) break;
  }
  return sum * std::exp(-x + a * std::log(x) - std::lgamma(a));
}

double gamma_cf(double a, double x) noexcept {  // Q(a,x) by Lentz, for x >= a+1
  double b = x + 1.0 - a, c = 1.0 / kTiny, d = 1.0 / b, h = d;
  for (int i = 1; i < 100000; ++i) {
    const double an = -static_cast<double>(i) * (static_cast<double>(i) - a);
    b += 2.0;
    d = an * d + b; if (std::fabs(d) < kTiny) d = kTiny;
    c = b + an / c; if (std::fabs(c) < kTiny) c = kTiny;
    d = 1.0 / d;
    const double del = d * c;
    h *= del;
    if (std::fabs(del - 1.0) < kEps) break;
  }
  return std::exp(-x + a * std::log(x) - std::lgamma(a)) * h;
}

double beta_density_log(double a, double b, double x) noexcept {
  return (a - 1.0) * std::log(x) + (b - 1.0) * std::log1p(-x) - log_beta(a, b);
}

// x with 1 - I_x(a,b) = q (upper quantile), by bisection refined with Newton steps.
double beta_upper_quantile(double a, double b, double q) noexcept {
  double lo = 0.0, hi = 1.0, x = 0.5;
  for (int it = 0; it < 2000; ++it) {
    const double g = inc_beta_c(a, b, x, 1.0 - x) - q;  // decreasing in x
    if (g > 0.0) lo = x; else hi = x;
    const double dens = std::exp(beta_density_log(a, b, x));
    double next = x + g / dens;                          // Newton on the decreasing function
    if (!(next > lo && next < hi) || !std::isfinite(next)) next = 0.5 * (lo + hi);
    if (std::fabs(next - x) <= 1e-16 * std::max(x, 1e-300) || hi - lo < 1e-300) return next;
    x = next;
  }
  return x;
}

}  // namespace

double normal_cdf(double x) noexcept { return 0.5 * std::erfc(-x / std::sqrt(2.0)); }
double normal_sf(double x) noexcept { return 0.5 * std::erfc(x / std::sqrt(2.0)); }

double normal_quantile(double p) noexcept {
  if (!(p > 0.0 && p < 1.0)) {
    if (p == 0.0) return -std::numeric_limits<double>::infinity();
    if (p == 1.0) return std::numeric_limits<double>::infinity();
    return kNaN;
  }
  const double q = p - 0.5;
  double val;
  if (std::fabs(q) <= 0.425) {
    const double r = 0.180625 - q * q;
    val = q * (((((((r * 2509.0809287301226727 + 33430.575583588128105) * r + 67265.770927008700853) * r +
                   45921.953931549871457) * r + 13731.693765509461125) * r + 1971.5909503065514427) * r +
                 133.14166789178437745) * r + 3.387132872796366608) /
          (((((((r * 5226.495278852545925 + 28729.085735721942674) * r + 39307.89580009271061) * r +
               21213.794301586595867) * r + 5394.1960214247511077) * r + 687.1870074920579083) * r +
            42.313330701600911252) * r + 1.0);
  } else {
    double r = q < 0.0 ? p : 1.0 - p;
    r = std::sqrt(-std::log(r));
    if (r <= 5.0) {
      r -= 1.6;
      val = (((((((r * 7.7454501427834140764e-4 + 0.0227238449892691845833) * r + 0.24178072517745061177) * r +
                 1.27045825245236838258) * r + 3.64784832476320460504) * r + 5.7694972214606914055) * r +
              4.6303378461565452959) * r + 1.42343711074968357734) /
            (((((((r * 1.05075007164441684324e-9 + 5.475938084995344946e-4) * r + 0.0151986665636164571966) * r +
                 0.14810397642748007459) * r + 0.68976733498510000455) * r + 1.6763848301838038494) * r +
              2.05319162663775882187) * r + 1.0);
    } else {
      r -= 5.0;
      val = (((((((r * 2.01033439929228813265e-7 + 2.71155556874348757815e-5) * r + 0.0012426609473880784386) * r +
                 0.026532189526576123093) * r + 0.29656057182850489123) * r + 1.7848265399172913358) * r +
              5.4637849111641143699) * r + 6.6579046435011037772) /
            (((((((r * 2.04426310338993978564e-15 + 1.4215117583164458887e-7) * r + 1.8463183175100546818e-5) * r +
                 7.868691311456132591e-4) * r + 0.0148753612908506148525) * r + 0.13692988092273580531) * r +
              0.59983220655588793769) * r + 1.0);
    }
    if (q < 0.0) val = -val;
  }
  // One Newton step on the tail that is small, against our own accurate cdf.
  const double dens = std::exp(-0.5 * val * val) / std::sqrt(2.0 * M_PI);
  if (dens > 0.0) {
    if (p < 0.5) val -= (normal_cdf(val) - p) / dens;
    else val += (normal_sf(val) - (1.0 - p)) / dens;
  }
  return val;
}

double inc_beta(double a, double b, double x, double y) noexcept {
  if (x <= 0.0) return 0.0;
  if (y <= 0.0) return 1.0;
  if (x < (a + 1.0) / (a + b + 2.0)) return beta_tail(a, b, x, y);
  return 1.0 - beta_tail(b, a, y, x);
}

double inc_beta_c(double a, double b, double x, double y) noexcept {
  if (x <= 0.0) return 1.0;
  if (y <= 0.0) return 0.0;
  if (x < (a + 1.0) / (a + b + 2.0)) return 1.0 - beta_tail(a, b, x, y);
  return beta_tail(b, a, y, x);
}

double gamma_p(double a, double x) noexcept {
  if (x <= 0.0) return 0.0;
  if (x < a + 1.0) return gamma_series(a, x);
  return 1.0 - gamma_cf(a, x);
}

double gamma_q(double a, double x) noexcept {
  if (x <= 0.0) return 1.0;
  if (x < a + 1.0) return 1.0 - gamma_series(a, x);
  return gamma_cf(a, x);
}

double t_cdf(double t, double df) noexcept {
  const double t2 = t * t;
  const double half_tail = 0.5 * inc_beta(0.5 * df, 0.5, df / (df + t2), t2 / (df + t2));
  return t < 0.0 ? half_tail : 1.0 - half_tail;
}

double t_sf_two_sided(double t, double df) noexcept {
  const double t2 = t * t;
  return inc_beta(0.5 * df, 0.5, df / (df + t2), t2 / (df + t2));
}

double f_cdf(double f, double df1, double df2) noexcept {
  if (f <= 0.0) return 0.0;
  const double den = df1 * f + df2;
  return inc_beta(0.5 * df1, 0.5 * df2, df1 * f / den, df2 / den);
}

double f_sf(double f, double df1, double df2) noexcept {
  if (f <= 0.0) return 1.0;
  const double den = df1 * f + df2;
  return inc_beta_c(0.5 * df1, 0.5 * df2, df1 * f / den, df2 / den);
}

double f_quantile(double p, double df1, double df2) noexcept {
  if (!(p > 0.0 && p < 1.0)) return kNaN;
  const double x = beta_upper_quantile(0.5 * df1, 0.5 * df2, 1.0 - p);
  return df2 * x / (df1 * (1.0 - x));
}

double chisq_cdf(double x, double df) noexcept { return gamma_p(0.5 * df, 0.5 * x); }
double chisq_sf(double x, double df) noexcept { return gamma_q(0.5 * df, 0.5 * x); }

// Poisson(ncp/2) mixture of central chi-squares, summed outwards from the Poisson mode.
double noncentral_chisq_cdf(double x, double df, double ncp) noexcept {
  if (x <= 0.0) return 0.0;
  if (ncp <= 0.0) return chisq_cdf(x, df);
  const double lam = 0.5 * ncp;
  const double j0 = std::floor(lam);
  auto weight = [lam](double j) { return std::exp(-lam + j * std::log(lam) - std::lgamma(j + 1.0)); };
  double sum = 0.0;
  for (double j = j0; j >= 0.0; j -= 1.0) {
    const double term = weight(j) * chisq_cdf(x, df + 2.0 * j);
    sum += term;
    if (term < 1e-18 * sum && j < j0 - 5.0) break;
  }
  for (double j = j0 + 1.0;; j += 1.0) {
    const double w = weight(j);
    const double term = w * chisq_cdf(x, df + 2.0 * j);
    sum += term;
    if ((w < 1e-18 && j > lam) || (term < 1e-18 * sum && j > j0 + 5.0)) break;
  }
  return std::min(sum, 1.0);
}

}  // namespace fm::stats
