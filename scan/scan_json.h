// The JSON of a scan's results, one form for the CLI (`facemorph features|scan --json`) and the
// daemon (its socket replies and stored quality): measurements, fit, landmarks, quality.
#pragma once

#include <nlohmann/json.hpp>

#include "algo/features/face_measurements.h"
#include "algo/ssm/fit_shape_model.h"
#include "scan/scan_session.h"

namespace fm::scan {

// Keys: d_eye_mm, morpho_e_mm, morpho_g_mm, annuli_mm2, ab_mm, morpho_e, morpho_g, annuli, ab,
// morpho_e_curve_mm, morpho_g_curve_mm, ab_points (metres), ab_path_lowest_below_chin_mm,
// ab_path_below_chin, ab_lambda {nose, chin}, geodesic_method, params, landmarks (snapped,
// metres) and snap_distance_mm.
nlohmann::ordered_json measurements_to_json(const FaceMeasurements& m, const MeasurementParams& p);

// {"rms_mm", "inlier_share", "iterations", "scale", "shape_sd", "modes_at_limit", "confidence": {...},
//  "projection_mm": {...}}
nlohmann::ordered_json fit_to_json(const ssm::ShapeFit& fit);

// {"left_eye": [x,y,z], ...} (metres)
nlohmann::ordered_json landmarks_to_json_object(const FaceLandmarks& lm);

// {"frames_total", "frames_fused", "frames_lost", "frames_without_head", "fit" (if fitted),
//  "trusted", "reasons", "ab_trusted", "ab_reason" (when AB is not trusted)}
nlohmann::ordered_json quality_to_json(const FrameSummary& frames, const ScanVerdict& v);

// The whole result of a trusted scan: measurements_to_json + "landmarks_fitted" + "quality";
// of an untrusted one: {"quality": ...} only.
nlohmann::ordered_json verdict_to_json(const FrameSummary& frames, const ScanVerdict& v, const MeasurementParams& p);

}  // namespace fm::scan
