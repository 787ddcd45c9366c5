// When a landmark fit can be trusted (issue 14, point 3): the rule that `landmarks`, `scan` and
// the daemon apply to a ShapeFit before its landmarks are used, as a pure function of the fit
// and a limits struct, so that one rule is calibrated and tested once.
//
// A doubt is one reason not to trust the fit: the residual of the fit, the share of the
// model's face region that found the scan, a landmark off the mesh or with a low confidence.
// Empty = trusted.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "algo/ssm/fit_shape_model.h"

namespace fm::ssm {

struct TrustLimits {
  double max_rms_m = 0.002;          // the scan is not a face like the model's, or the fit is off
  double min_inlier_share = 0.45;    // too little of the model's face region found the scan
  double min_confidence = 0.3;       // a landmark's neighbourhood did not fit
};

enum class DoubtKind : std::uint8_t { kResidual, kInlierShare, kLandmarkOffMesh, kLandmarkConfidence };

struct FitDoubt {
  DoubtKind kind = DoubtKind::kResidual;
  std::int32_t landmark = -1;  // 0..3 (left_eye, right_eye, nose_tip, chin) for landmark doubts
  double value = 0.0, limit = 0.0;
  std::string text() const;    // one short phrase, e.g. "left_eye confidence 0.13 < 0.30"
};

// The doubts about `fit` under `limits`, in a fixed order. Pure; allocates the vector.
std::vector<FitDoubt> assess_fit(const ShapeFit& fit, const TrustLimits& limits = {});

// Name of landmark j in FaceLandmarks order.
const char* landmark_name(std::int32_t j) noexcept;

}  // namespace fm::ssm
