#include "scan/scan_trust.h"

#include <cstdio>

namespace fm::scan {

std::vector<std::string> fit_doubts(const ssm::ShapeFit& fit, const TrustLimits& limits) {
  std::vector<std::string> out;
  for (const ssm::FitDoubt& d : ssm::assess_fit(fit, limits)) out.push_back(d.text());
  return out;
}

Result<ssm::ShapeFit> fit_landmarks(const ssm::ShapeModel& model, const TriMesh& mesh, const ssm::FitParams& params,
                                    const TrustLimits& limits) {
  // The starts after the first found and trusted one are not computed (choose_start takes it).
  auto fits = ssm::fit_shape_model_starts(model, mesh, params,
                                          [&limits](const ssm::ShapeFit& f) { return ssm::found_and_trusted(f, limits); });
  if (!fits) return std::move(fits).error();
  return std::move((*fits)[ssm::choose_start(*fits, limits)]);
}

std::string fused_doubt(int fused, int frames, const TrustLimits& limits) {
  if (fused >= limits.min_fused_share * frames) return {};
  return "only " + std::to_string(fused) + " of " + std::to_string(frames) + " frames were fused";
}

std::string ab_doubt(const FaceMeasurements& m) {
  if (m.ab.below_chin) return {};
  char buf[160];
  std::snprintf(buf, sizeof buf, "the AB_{%.2f,%.2f} path does not pass below the chin (its lowest point is %.1f mm above it)",
                m.ab.lambda_nose, m.ab.lambda_chin, -m.ab.path_lowest_below_chin_m * 1e3);
  return buf;
}

}  // namespace fm::scan
