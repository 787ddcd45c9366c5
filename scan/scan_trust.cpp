#include "scan/scan_trust.h"

#include <cstdio>

namespace fm::scan {

std::vector<std::string> fit_doubts(const ssm::ShapeFit& fit, const TrustLimits& limits) {
  std::vector<std::string> out;
  char buf[160];
  if (fit.rms_m > limits.max_rms_m) {
    std::snprintf(buf, sizeof buf, "model fit residual %.2f mm > %.2f mm", fit.rms_m * 1e3, limits.max_rms_m * 1e3);
    out.emplace_back(buf);
  }
  if (fit.inlier_share < limits.min_inlier_share) {
    std::snprintf(buf, sizeof buf, "only %.0f %% of the model's face region found the mesh (< %.0f %%)",
                  100 * fit.inlier_share, 100 * limits.min_inlier_share);
    out.emplace_back(buf);
  }
  for (std::size_t j = 0; j < 4; ++j) {
    if (!fit.projected[j]) {
      out.emplace_back(std::string(kLandmarkNames[j]) + " is off the mesh");
    } else if (fit.confidence[j] < limits.min_confidence) {
      std::snprintf(buf, sizeof buf, "%s confidence %.2f < %.2f", kLandmarkNames[j], fit.confidence[j], limits.min_confidence);
      out.emplace_back(buf);
    }
  }
  return out;
}

std::string fused_doubt(int fused, int frames, const TrustLimits& limits) {
  if (fused >= limits.min_fused_share * frames) return {};
  return "only " + std::to_string(fused) + " of " + std::to_string(frames) + " frames were fused";
}

}  // namespace fm::scan
