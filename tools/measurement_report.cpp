#include "tools/measurement_report.h"

#include <cstdio>

#include "tools/commands.h"

namespace fm::tools {

std::string measurements_to_text(const FaceMeasurements& m) {
  char buf[1024];
  std::snprintf(buf, sizeof buf,
                "D_eye      %8.2f mm\n"
                "Morpho_E   %8.2f mm    %7.4f x D_eye\n"
                "Morpho_G   %8.2f mm    %7.4f x D_eye   (%s geodesics)\n"
                "Annuli     %8.1f mm2   %7.4f x D_eye^2\n"
                "AB         %8.2f mm    %7.4f x D_eye   (lambda %.2f / %.2f, path lowest %.1f mm below the chin%s)\n"
                "snapped    eyes %.2f / %.2f mm, nose %.2f mm, chin %.2f mm\n",
                m.d_eye_m * 1e3, m.morpho_e_m * 1e3, m.morpho_e(), m.morpho_g_m * 1e3, m.morpho_g(),
                geodesic_method_name(m.geodesic), m.annuli_m2 * 1e6, m.annuli(), m.ab.length_m * 1e3,
                m.ab_normalised(), m.ab.lambda_nose, m.ab.lambda_chin, m.ab.path_lowest_below_chin_m * 1e3,
                m.ab.below_chin ? "" : ": NOT below the chin, not the paper's AB", m.landmarks.snap_distance_m[0] * 1e3,
                m.landmarks.snap_distance_m[1] * 1e3, m.landmarks.snap_distance_m[2] * 1e3,
                m.landmarks.snap_distance_m[3] * 1e3);
  return buf;
}

int exit_status_for(const Error& e) {
  switch (e.code) {
    case ErrorCode::kBoundaryTooClose:
    case ErrorCode::kNotFound:
    case ErrorCode::kNumerical:
      return kExitNotMeasurable;
    default:
      return kExitBadInput;
  }
}

}  // namespace fm::tools
