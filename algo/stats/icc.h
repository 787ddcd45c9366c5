// Intraclass correlations in the six Shrout & Fleiss (1979) forms from the two-way ANOVA of an
// n subjects x k raters table, with F, df, p and 95% bounds exactly as psych::ICC(lmer = FALSE)
// reports them (including its Satterthwaite-style df for the ICC2 bounds).
#pragma once

#include <array>

#include <Eigen/Core>

#include "algo/core/result.h"

namespace fm::stats {

struct IccForm {
  double value = 0.0, f = 0.0, df1 = 0.0, df2 = 0.0, p = 0.0, lower = 0.0, upper = 0.0;
};

enum class IccType : std::uint8_t { kIcc1, kIcc2, kIcc3, kIcc1k, kIcc2k, kIcc3k };
inline constexpr std::array<const char*, 6> kIccNames{"ICC1", "ICC2", "ICC3", "ICC1k", "ICC2k", "ICC3k"};

struct IccResult {
  int n = 0, k = 0;
  double ms_rows = 0.0, ms_cols = 0.0, ms_error = 0.0, ms_within = 0.0;  // MSB, MSJ, MSE, MSW
  std::array<IccForm, 6> forms{};                                       // indexed by IccType
  const IccForm& operator[](IccType t) const { return forms[static_cast<std::size_t>(t)]; }
};

// ratings: one row per subject, one column per rater, complete. kInvalidArgument for n < 2 or
// k < 2, or when there is no residual variance.
Result<IccResult> icc(const Eigen::MatrixXd& ratings, double alpha = 0.05);

}  // namespace fm::stats
