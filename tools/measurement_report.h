// Turns FaceMeasurements into the CLI's JSON object and its human-readable table.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "algo/features/face_measurements.h"

namespace fm::tools {

// Keys: d_eye_mm, morpho_e_mm, morpho_g_mm, annuli_mm2, ab_mm, morpho_e, morpho_g, annuli, ab,
// morpho_e_curve_mm, morpho_g_curve_mm, ab_points (metres), ab_path_lowest_below_chin_mm,
// ab_path_below_chin, ab_lambda {nose, chin}, geodesic_method, params, landmarks (snapped,
// metres) and snap_distance_mm.
nlohmann::ordered_json measurements_to_json(const FaceMeasurements& m, const MeasurementParams& p);

std::string measurements_to_text(const FaceMeasurements& m);

// A scan does not count an AB whose path does not pass below the chin (it is not the paper's
// measurement): the reason, or an empty string when the path runs through the neck.
std::string ab_path_doubt(const FaceMeasurements& m);

// Exit status for a failed measurement: kExitNotMeasurable when the scan does not cover the
// measurement, kExitBadInput when the input itself is wrong.
int exit_status_for(const Error& e);

}  // namespace fm::tools
