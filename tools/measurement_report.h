// Turns FaceMeasurements into the CLI's JSON object and its human-readable table.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "algo/features/face_measurements.h"

namespace fm::tools {

// Keys: d_eye_mm, morpho_e_mm, morpho_g_mm, annuli_mm2, ab_mm, morpho_e, morpho_g, annuli, ab,
// morpho_e_curve_mm, morpho_g_curve_mm, ab_points (metres), ab_path_lowest_below_chin_mm,
// geodesic_method, params, landmarks (snapped, metres) and snap_distance_mm.
nlohmann::ordered_json measurements_to_json(const FaceMeasurements& m, const MeasurementParams& p);

std::string measurements_to_text(const FaceMeasurements& m);

// Exit status for a failed measurement: kExitNotMeasurable when the scan does not cover the
// measurement, kExitBadInput when the input itself is wrong.
int exit_status_for(const Error& e);

}  // namespace fm::tools
