#include "algo/stats/ks_test.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "algo/stats/descriptives.h"
#include "algo/stats/special_functions.h"

namespace fm::stats {
namespace {

using Mat = Eigen::MatrixXd;

// Matrix power with a decimal exponent kept apart, as m_power() in R's ks.c.
void matrix_power(const Mat& a, int ea, Mat& v, int& ev, int n) {
  if (n == 1) { v = a; ev = ea; return; }
  matrix_power(a, ea, v, ev, n / 2);
  const Mat b = v * v;
  const int eb = 2 * ev;
  if (n % 2 == 0) { v = b; ev = eb; }
  else { v = a * b; ev = ea + eb; }
  const Eigen::Index mid = v.rows() / 2;
  if (v(mid, mid) > 1e140) { v *= 1e-140; ev += 140; }
}

}  // namespace

double kolmogorov_cdf_exact(double d, int n) {
  const double nd = static_cast<double>(n) * d;
  if (nd > 500.0) return std::numeric_limits<double>::quiet_NaN();
  const int k = static_cast<int>(nd) + 1;
  const int m = 2 * k - 1;
  const double h = static_cast<double>(k) - nd;
  Mat hm(m, m);
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < m; ++j) hm(i, j) = (i - j + 1 < 0) ? 0.0 : 1.0;
  for (int i = 0; i < m; ++i) {
    hm(i, 0) -= std::pow(h, i + 1);
    hm(m - 1, i) -= std::pow(h, m - i);
  }
  hm(m - 1, 0) += (2.0 * h - 1.0 > 0.0) ? std::pow(2.0 * h - 1.0, m) : 0.0;
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < m; ++j)
      if (i - j + 1 > 0)
        for (int g = 1; g <= i - j + 1; ++g) hm(i, j) /= static_cast<double>(g);
  Mat q;
  int eq = 0;
  matrix_power(hm, 0, q, eq, n);
  double s = q(k - 1, k - 1);
  for (int i = 1; i <= n; ++i) {
    s = s * static_cast<double>(i) / static_cast<double>(n);
    if (s < 1e-140) { s *= 1e140; eq -= 140; }
  }
  return s * std::pow(10.0, eq);
}

double kolmogorov_sf_asymptotic(double x) noexcept {
  if (!(x > 0.0)) return 1.0;
  if (x < 1.0) {  // theta-function form: K(x) = sqrt(2 pi)/x sum_k exp(-(2k-1)^2 pi^2 / (8 x^2))
    const double z = -(M_PI * M_PI / 8.0) / (x * x);
    double s = 0.0;
    for (int k = 1; k < 200; k += 2) {
      const double term = std::exp(static_cast<double>(k * k) * z);
      s += term;
      if (term < 1e-300 || term < s * 1e-17) break;
    }
    return 1.0 - s * std::sqrt(2.0 * M_PI) / x;
  }
  // 1 - K(x) = 2 sum_{k>=1} (-1)^(k-1) exp(-2 k^2 x^2), summed directly (no cancellation against 1).
  double sum = 0.0, sign = 1.0;
  for (int k = 1; k < 1000; ++k) {
    const double kd = static_cast<double>(k);
    const double term = 2.0 * std::exp(-2.0 * kd * kd * x * x);
    sum += sign * term;
    sign = -sign;
    if (term < 1e-300 || term < std::fabs(sum) * 1e-17) break;
  }
  return sum;
}

double lilliefors_p(double d, int n) noexcept {
  const double nn = static_cast<double>(n);
  double kd = d, nd = nn;
  if (n > 100) { kd = d * std::pow(nn / 100.0, 0.49); nd = 100.0; }
  double p = std::exp(-7.01256 * kd * kd * (nd + 2.78019) + 2.99587 * kd * std::sqrt(nd + 2.78019) - 0.122119 +
                      0.974598 / std::sqrt(nd) + 1.67997 / nd);
  if (p > 0.1) {
    const double kk = (std::sqrt(nn) - 0.01 + 0.85 / std::sqrt(nn)) * d;
    if (kk <= 0.302) p = 1.0;
    else if (kk <= 0.5) p = 2.76773 - 19.828315 * kk + 80.709644 * kk * kk - 138.55152 * kk * kk * kk + 81.218052 * std::pow(kk, 4);
    else if (kk <= 0.9) p = -4.901232 + 40.662806 * kk - 97.490286 * kk * kk + 94.029866 * kk * kk * kk - 32.355711 * std::pow(kk, 4);
    else if (kk <= 1.31) p = 6.198765 - 19.558097 * kk + 23.186922 * kk * kk - 12.234627 * kk * kk * kk + 2.423045 * std::pow(kk, 4);
    else p = 0.0;
  }
  return p;
}

Result<KsNormalResult> ks_normal(const Eigen::VectorXd& x) {
  const Descriptives d = describe(x);
  if (d.n < 3) {
    return make_error(ErrorCode::kInvalidArgument, "normality tests need at least 3 values, got " + std::to_string(d.n));
  }
  if (!(d.sd > 0.0)) return make_error(ErrorCode::kInvalidArgument, "normality test undefined: all values are equal");
  std::vector<double> s(x.data(), x.data() + x.size());
  std::sort(s.begin(), s.end());
  KsNormalResult r;
  r.n = d.n;
  const double n = static_cast<double>(d.n);
  double dmax = 0.0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const double f = normal_cdf((s[i] - d.mean) / d.sd);
    const double fi = static_cast<double>(i);
    dmax = std::max({dmax, f - fi / n, (fi + 1.0) / n - f});
    if (i > 0 && s[i] == s[i - 1]) r.ties = true;
  }
  r.d = dmax;
  const double cdf = kolmogorov_cdf_exact(dmax, d.n);
  r.p_exact = std::isnan(cdf) ? cdf : std::clamp(1.0 - cdf, 0.0, 1.0);
  r.p_asymptotic = std::clamp(kolmogorov_sf_asymptotic(std::sqrt(n) * dmax), 0.0, 1.0);
  r.p_lilliefors = d.n < 5 ? std::numeric_limits<double>::quiet_NaN() : lilliefors_p(dmax, d.n);
  return r;
}

}  // namespace fm::stats
