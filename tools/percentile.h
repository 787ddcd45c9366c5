// The q-quantile of a sample with linear interpolation between order statistics (R's type 7),
// for the CLI's reports (medians, p95 of per-frame figures). 0 for an empty sample.
#pragma once

#include <algorithm>
#include <cstddef>
#include <vector>

namespace fm::tools {

inline double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const auto i = static_cast<std::size_t>(pos);
  const double f = pos - static_cast<double>(i);
  return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
}

}  // namespace fm::tools
