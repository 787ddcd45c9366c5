// The CLI's human-readable table of FaceMeasurements and its exit status for measurement
// errors (the JSON forms are shared with the daemon: scan/scan_json.h).
#pragma once

#include <string>

#include "algo/features/face_measurements.h"
#include "scan/scan_json.h"

namespace fm::tools {

using scan::measurements_to_json;

std::string measurements_to_text(const FaceMeasurements& m);

// Exit status for a failed measurement: kExitNotMeasurable when the scan does not cover the
// measurement, kExitBadInput when the input itself is wrong.
int exit_status_for(const Error& e);

}  // namespace fm::tools
