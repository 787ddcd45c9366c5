#include "tools/measurement_report.h"

#include <cstdio>

#include "tools/commands.h"

namespace fm::tools {
namespace {

nlohmann::ordered_json point(const Vec3& p) { return nlohmann::ordered_json::array({p.x(), p.y(), p.z()}); }

nlohmann::ordered_json curve_mm(const std::vector<double>& curve_m) {
  auto a = nlohmann::ordered_json::array();
  for (double v : curve_m) a.push_back(v * 1e3);
  return a;
}

}  // namespace

nlohmann::ordered_json measurements_to_json(const FaceMeasurements& m, const MeasurementParams& p) {
  nlohmann::ordered_json j;
  j["d_eye_mm"] = m.d_eye_m * 1e3;
  j["morpho_e_mm"] = m.morpho_e_m * 1e3;
  j["morpho_g_mm"] = m.morpho_g_m * 1e3;
  j["annuli_mm2"] = m.annuli_m2 * 1e6;
  j["ab_mm"] = m.ab.length_m * 1e3;
  j["morpho_e"] = m.morpho_e();
  j["morpho_g"] = m.morpho_g();
  j["annuli"] = m.annuli();
  j["ab"] = m.ab_normalised();
  j["morpho_e_curve_mm"] = curve_mm(m.morpho_e_curve_m);
  j["morpho_g_curve_mm"] = curve_mm(m.morpho_g_curve_m);
  j["ab_points"] = nlohmann::ordered_json::array({point(m.ab.points[0]), point(m.ab.points[1])});
  j["ab_path_lowest_below_chin_mm"] = m.ab.path_lowest_below_chin_m * 1e3;
  j["ab_path_below_chin"] = m.ab.below_chin;  // false: not the paper's AB (crosses the lips or cheeks)
  j["ab_lambda"] = {{"nose", m.ab.lambda_nose}, {"chin", m.ab.lambda_chin}};
  j["geodesic_method"] = geodesic_method_name(m.geodesic);
  j["params"] = {{"steps", p.steps},
                 {"k_e", p.k_e},
                 {"k_g", p.k_g},
                 {"k_annulus_inner", p.k_annulus_inner},
                 {"k_annulus_outer", p.k_annulus_outer},
                 {"lambda_nose", p.lambda_nose},
                 {"lambda_chin", p.lambda_chin}};
  const auto& L = m.landmarks.on_surface;
  j["landmarks"] = {{"left_eye", point(L.left_eye)},
                    {"right_eye", point(L.right_eye)},
                    {"nose_tip", point(L.nose_tip)},
                    {"chin", point(L.chin)}};
  const auto& s = m.landmarks.snap_distance_m;
  j["snap_distance_mm"] = {
      {"left_eye", s[0] * 1e3}, {"right_eye", s[1] * 1e3}, {"nose_tip", s[2] * 1e3}, {"chin", s[3] * 1e3}};
  return j;
}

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

std::string ab_path_doubt(const FaceMeasurements& m) {
  if (m.ab.below_chin) return {};
  char buf[160];
  std::snprintf(buf, sizeof buf, "the AB_{%.2f,%.2f} path does not pass below the chin (its lowest point is %.1f mm above it)",
                m.ab.lambda_nose, m.ab.lambda_chin, -m.ab.path_lowest_below_chin_m * 1e3);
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
