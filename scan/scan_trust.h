// When a scan can be trusted (issue 7, issue 15): the rule that decides whether a scan's
// landmarks and measurements are kept. One rule for the CLI and the daemon.
#pragma once

#include <string>
#include <vector>

#include "algo/features/face_measurements.h"
#include "algo/ssm/fit_shape_model.h"
#include "algo/ssm/fit_trust.h"

namespace fm::scan {

// The fit's limits are the landmark trust rule's (algo/ssm/fit_trust.h: ssm::assess_fit, one rule
// calibrated on both test families, issue 14); the scan adds the share of frames fused.
struct TrustLimits : ssm::TrustLimits {
  double min_fused_share = 0.5;      // of the frames from the first with a head on
};

// Reasons not to trust the fit (empty = trusted), one short phrase each: ssm::assess_fit's.
std::vector<std::string> fit_doubts(const ssm::ShapeFit& fit, const TrustLimits& limits = {});

// The landmark fit the scan uses: every fitted start of the shape model fit
// (ssm::fit_shape_model_starts), the one ssm::choose_start picks under `limits`. Errors: those of
// the fit.
Result<ssm::ShapeFit> fit_landmarks(const ssm::ShapeModel& model, const TriMesh& mesh, const ssm::FitParams& params = {},
                                    const TrustLimits& limits = {});

// "only F of N frames were fused" when fused < min_fused_share * frames, else empty.
std::string fused_doubt(int fused, int frames, const TrustLimits& limits = {});

// An AB whose path does not pass below the chin is not the paper's measurement (issue 14,
// point 5): the reason, or an empty string when the path runs through the neck. The scan stays
// trusted for the other three measurements; AB is not counted.
std::string ab_doubt(const FaceMeasurements& m);

// The four landmark names in the order of ShapeFit's arrays.
inline constexpr const char* kLandmarkNames[4] = {"left_eye", "right_eye", "nose_tip", "chin"};

}  // namespace fm::scan
