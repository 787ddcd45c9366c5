// When a scan can be trusted (issue 7, issue 15): the rule that decides whether a scan's
// landmarks and measurements are kept. One rule for the CLI and the daemon.
#pragma once

#include <string>
#include <vector>

#include "algo/ssm/fit_shape_model.h"

namespace fm::scan {

struct TrustLimits {
  double min_fused_share = 0.5;      // of the frames from the first with a head on
  double max_rms_m = 0.002;          // the scan is not a face like the model's, or the fit is off
  double min_inlier_share = 0.45;    // too little of the model's face region found the scan
  double min_confidence = 0.3;       // a landmark's neighbourhood did not fit
};

// Reasons not to trust the fit (empty = trusted), one short phrase each.
std::vector<std::string> fit_doubts(const ssm::ShapeFit& fit, const TrustLimits& limits = {});

// "only F of N frames were fused" when fused < min_fused_share * frames, else empty.
std::string fused_doubt(int fused, int frames, const TrustLimits& limits = {});

// The four landmark names in the order of ShapeFit's arrays.
inline constexpr const char* kLandmarkNames[4] = {"left_eye", "right_eye", "nose_tip", "chin"};

}  // namespace fm::scan
