#include "algo/stats/shapiro_wilk.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "algo/stats/special_functions.h"

namespace fm::stats {
namespace {

// cc[0] + cc[1] x + ... + cc[nord-1] x^(nord-1), as poly() in swilk.c.
double poly(const double* cc, int nord, double x) noexcept {
  double ret = cc[0];
  if (nord > 1) {
    double p = x * cc[nord - 1];
    for (int j = nord - 2; j > 0; --j) p = (p + cc[j]) * x;
    ret += p;
  }
  return ret;
}

// Royston's coefficients a[1..n/2] (positive, for the upper half of the order statistics).
std::vector<double> coefficients(int n) {
  static constexpr double c1[6] = {0.0, 0.221157, -0.147981, -2.07119, 4.434685, -2.706056};
  static constexpr double c2[6] = {0.0, 0.042981, -0.293762, -1.752461, 5.682633, -3.582633};
  const int nn2 = n / 2;
  std::vector<double> a(static_cast<std::size_t>(nn2) + 1, 0.0);
  const double an = static_cast<double>(n);
  if (n == 3) { a[1] = std::sqrt(0.5); return a; }
  const double an25 = an + 0.25;
  double summ2 = 0.0;
  for (int i = 1; i <= nn2; ++i) {
    a[static_cast<std::size_t>(i)] = normal_quantile((static_cast<double>(i) - 0.375) / an25);
    summ2 += a[static_cast<std::size_t>(i)] * a[static_cast<std::size_t>(i)];
  }
  summ2 *= 2.0;
  const double ssumm2 = std::sqrt(summ2), rsn = 1.0 / std::sqrt(an);
  const double a1 = poly(c1, 6, rsn) - a[1] / ssumm2;
  int i1;
  double fac;
  if (n > 5) {
    i1 = 3;
    const double a2 = -a[2] / ssumm2 + poly(c2, 6, rsn);
    fac = std::sqrt((summ2 - 2.0 * (a[1] * a[1]) - 2.0 * (a[2] * a[2])) / (1.0 - 2.0 * (a1 * a1) - 2.0 * (a2 * a2)));
    a[2] = a2;
  } else {
    i1 = 2;
    fac = std::sqrt((summ2 - 2.0 * (a[1] * a[1])) / (1.0 - 2.0 * (a1 * a1)));
  }
  a[1] = a1;
  for (int i = i1; i <= nn2; ++i) a[static_cast<std::size_t>(i)] /= -fac;
  return a;
}

}  // namespace

Result<ShapiroWilkResult> shapiro_wilk(const Eigen::VectorXd& xin) {
  const int n = static_cast<int>(xin.size());
  if (n < 3 || n > 5000) {
    return make_error(ErrorCode::kInvalidArgument, "Shapiro-Wilk needs 3 to 5000 values, got " + std::to_string(n));
  }
  std::vector<double> x(xin.data(), xin.data() + xin.size());
  std::sort(x.begin(), x.end());
  const double range = x.back() - x.front();
  if (!(range > 1e-19 * std::max(1.0, std::fabs(x.back())))) {
    return make_error(ErrorCode::kInvalidArgument, "Shapiro-Wilk undefined: all values are equal");
  }
  const std::vector<double> a = coefficients(n);
  // Full antisymmetric coefficient vector: lower half negative, upper half positive.
  std::vector<double> coef(static_cast<std::size_t>(n), 0.0);
  for (int i = 0; i < n / 2; ++i) {
    coef[static_cast<std::size_t>(i)] = -a[static_cast<std::size_t>(i + 1)];
    coef[static_cast<std::size_t>(n - 1 - i)] = a[static_cast<std::size_t>(i + 1)];
  }
  // W as the squared correlation of data and coefficients; W1 = 1 - W without cancellation.
  double sa = 0.0, sx = 0.0;
  for (int i = 0; i < n; ++i) { sa += coef[static_cast<std::size_t>(i)]; sx += x[static_cast<std::size_t>(i)] / range; }
  sa /= n; sx /= n;
  double ssa = 0.0, ssx = 0.0, sax = 0.0;
  for (int i = 0; i < n; ++i) {
    const double asa = coef[static_cast<std::size_t>(i)] - sa, xsx = x[static_cast<std::size_t>(i)] / range - sx;
    ssa += asa * asa; ssx += xsx * xsx; sax += asa * xsx;
  }
  const double ssassx = std::sqrt(ssa * ssx);
  const double w1 = (ssassx - sax) * (ssassx + sax) / (ssa * ssx);
  ShapiroWilkResult r;
  r.n = n;
  r.w = 1.0 - w1;
  if (n == 3) {
    constexpr double pi6 = 1.90985931710274, stqr = 1.04719755119660;
    r.p = std::max(0.0, pi6 * (std::asin(std::sqrt(r.w)) - stqr));
    return r;
  }
  static constexpr double g[2] = {-2.273, 0.459};
  static constexpr double c3[4] = {0.544, -0.39978, 0.025054, -6.714e-4};
  static constexpr double c4[4] = {1.3822, -0.77857, 0.062767, -0.0020322};
  static constexpr double c5[4] = {-1.5861, -0.31082, -0.083751, 0.0038915};
  static constexpr double c6[3] = {-0.4803, -0.082676, 0.0030302};
  double y = std::log(w1);
  const double an = static_cast<double>(n), xx = std::log(an);
  double m, s;
  if (n <= 11) {
    const double gamma = poly(g, 2, an);
    if (y >= gamma) { r.p = 1e-99; return r; }
    y = -std::log(gamma - y);
    m = poly(c3, 4, an);
    s = std::exp(poly(c4, 4, an));
  } else {
    m = poly(c5, 4, xx);
    s = std::exp(poly(c6, 3, xx));
  }
  r.p = normal_sf((y - m) / s);
  return r;
}

}  // namespace fm::stats
