#include "algo/stats/icc.h"

#include <string>

#include "algo/stats/special_functions.h"

namespace fm::stats {

Result<IccResult> icc(const Eigen::MatrixXd& x, double alpha) {
  const auto n = static_cast<double>(x.rows()), k = static_cast<double>(x.cols());
  if (x.rows() < 2 || x.cols() < 2) {
    return make_error(ErrorCode::kInvalidArgument, "ICC needs at least 2 subjects and 2 raters, got " +
                                                       std::to_string(x.rows()) + " x " + std::to_string(x.cols()));
  }
  const double gm = x.mean();
  const double ss_total = (x.array() - gm).square().sum();
  const double ss_rows = k * (x.rowwise().mean().array() - gm).square().sum();
  const double ss_cols = n * (x.colwise().mean().array() - gm).square().sum();
  const double ss_error = ss_total - ss_rows - ss_cols;
  IccResult r;
  r.n = static_cast<int>(x.rows());
  r.k = static_cast<int>(x.cols());
  const double msb = ss_rows / (n - 1.0), msj = ss_cols / (k - 1.0), mse = ss_error / ((n - 1.0) * (k - 1.0));
  const double msw = (ss_cols + ss_error) / (n * (k - 1.0));
  if (!(mse > 0.0) || !(msw > 0.0)) {
    return make_error(ErrorCode::kInvalidArgument, "ICC undefined: the raters agree exactly (no residual variance)");
  }
  r.ms_rows = msb; r.ms_cols = msj; r.ms_error = mse; r.ms_within = msw;

  const double icc1 = (msb - msw) / (msb + (k - 1.0) * msw);
  const double icc2 = (msb - mse) / (msb + (k - 1.0) * mse + k * (msj - mse) / n);
  const double icc3 = (msb - mse) / (msb + (k - 1.0) * mse);
  const double icc1k = (msb - msw) / msb;
  const double icc2k = (msb - mse) / (msb + (msj - mse) / n);
  const double icc3k = (msb - mse) / msb;
  const double f11 = msb / msw, df11n = n - 1.0, df11d = n * (k - 1.0);
  const double f21 = msb / mse, df21n = n - 1.0, df21d = (n - 1.0) * (k - 1.0);
  const double p11 = f_sf(f11, df11n, df11d), p21 = f_sf(f21, df21n, df21d);
  const double q = 1.0 - alpha / 2.0;

  const double f1l = f11 / f_quantile(q, df11n, df11d), f1u = f11 * f_quantile(q, df11d, df11n);
  const double f3l = f21 / f_quantile(q, df21n, df21d), f3u = f21 * f_quantile(q, df21d, df21n);
  // ICC2 bounds with psych's approximate df v.
  const double fj = msj / mse;
  const double vn = (k - 1.0) * (n - 1.0) *
                    std::pow(k * icc2 * fj + n * (1.0 + (k - 1.0) * icc2) - k * icc2, 2.0);
  const double vd = (n - 1.0) * k * k * icc2 * icc2 * fj * fj + std::pow(n * (1.0 + (k - 1.0) * icc2) - k * icc2, 2.0);
  const double v = vn / vd;
  const double f2u = f_quantile(q, n - 1.0, v), f2l = f_quantile(q, v, n - 1.0);
  const double l2 = n * (msb - f2u * mse) / (f2u * (k * msj + (k * n - k - n) * mse) + n * msb);
  const double u2 = n * (f2l * msb - mse) / (k * msj + (k * n - k - n) * mse + n * f2l * msb);

  auto& fo = r.forms;
  fo[0] = {icc1, f11, df11n, df11d, p11, (f1l - 1.0) / (f1l + (k - 1.0)), (f1u - 1.0) / (f1u + k - 1.0)};
  fo[1] = {icc2, f21, df21n, df21d, p21, l2, u2};
  fo[2] = {icc3, f21, df21n, df21d, p21, (f3l - 1.0) / (f3l + k - 1.0), (f3u - 1.0) / (f3u + k - 1.0)};
  fo[3] = {icc1k, f11, df11n, df11d, p11, 1.0 - 1.0 / f1l, 1.0 - 1.0 / f1u};
  fo[4] = {icc2k, f21, df21n, df21d, p21, l2 * k / (1.0 + l2 * (k - 1.0)), u2 * k / (1.0 + u2 * (k - 1.0))};
  fo[5] = {icc3k, f21, df21n, df21d, p21, 1.0 - 1.0 / f3l, 1.0 - 1.0 / f3u};
  return r;
}

}  // namespace fm::stats
