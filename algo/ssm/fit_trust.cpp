#include "algo/ssm/fit_trust.h"

#include <array>
#include <cstdio>

namespace fm::ssm {

const char* landmark_name(std::int32_t j) noexcept {
  static constexpr std::array<const char*, 4> kNames{"left_eye", "right_eye", "nose_tip", "chin"};
  return j >= 0 && j < 4 ? kNames[static_cast<std::size_t>(j)] : "?";
}

std::string FitDoubt::text() const {
  char buf[160];
  switch (kind) {
    case DoubtKind::kResidual:
      std::snprintf(buf, sizeof buf, "model fit residual %.2f mm > %.2f mm", value * 1e3, limit * 1e3);
      break;
    case DoubtKind::kInlierShare:
      std::snprintf(buf, sizeof buf, "only %.0f %% of the model's face region found the mesh (< %.0f %%)", 100 * value,
                    100 * limit);
      break;
    case DoubtKind::kShapeSd:
      std::snprintf(buf, sizeof buf, "the face lies outside the shape model's span (shape %.2f sd rms > %.2f)", value, limit);
      break;
    case DoubtKind::kModesAtLimit:
      std::snprintf(buf, sizeof buf, "the face lies outside the shape model's span (%.0f shape modes at their limit > %.0f)",
                    value, limit);
      break;
    case DoubtKind::kLandmarkOffMesh:
      std::snprintf(buf, sizeof buf, "%s is off the mesh", landmark_name(landmark));
      break;
    case DoubtKind::kLandmarkConfidence:
      std::snprintf(buf, sizeof buf, "%s confidence %.2f < %.2f", landmark_name(landmark), value, limit);
      break;
  }
  return buf;
}

std::vector<FitDoubt> assess_fit(const ShapeFit& fit, const TrustLimits& limits) {
  std::vector<FitDoubt> out;
  out.reserve(8);  // at most 2 + 2 + 4 doubts (and no false -Wstringop-overflow of g++ 12 on growth)
  if (fit.rms_m > limits.max_rms_m) out.push_back({DoubtKind::kResidual, -1, fit.rms_m, limits.max_rms_m});
  if (fit.inlier_share < limits.min_inlier_share) {
    out.push_back({DoubtKind::kInlierShare, -1, fit.inlier_share, limits.min_inlier_share});
  }
  if (fit.shape_sd > limits.max_shape_sd) out.push_back({DoubtKind::kShapeSd, -1, fit.shape_sd, limits.max_shape_sd});
  if (fit.modes_at_limit > limits.max_modes_at_limit) {
    out.push_back({DoubtKind::kModesAtLimit, -1, static_cast<double>(fit.modes_at_limit),
                   static_cast<double>(limits.max_modes_at_limit)});
  }
  for (std::int32_t j = 0; j < 4; ++j) {
    const auto k = static_cast<std::size_t>(j);
    if (!fit.projected[k]) {
      out.push_back({DoubtKind::kLandmarkOffMesh, j, 0.0, 0.0});
    } else if (fit.confidence[k] < limits.min_confidence) {
      out.push_back({DoubtKind::kLandmarkConfidence, j, fit.confidence[k], limits.min_confidence});
    }
  }
  return out;
}

}  // namespace fm::ssm
