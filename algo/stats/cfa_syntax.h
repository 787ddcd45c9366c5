// The measurement part of lavaan's model syntax: one `factor =~ x1 + x2 + ...` per line or per
// `;`-separated statement; `#` starts a comment. Several factors are correlated (lavaan's cfa()
// default). Anything else (regressions `~`, covariances `~~`, modifiers `2*x`, higher-order
// factors) is refused with kUnsupported rather than misread.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "algo/core/result.h"

namespace fm::stats {

struct CfaModel {
  std::vector<std::string> factors;
  std::vector<std::string> observed;         // indicators in order of first appearance (lavaan's ov order)
  std::vector<std::vector<int>> indicators;  // per factor: indices into observed; [0] is the marker (loading 1)
};

Result<CfaModel> parse_cfa_syntax(std::string_view text);

}  // namespace fm::stats
