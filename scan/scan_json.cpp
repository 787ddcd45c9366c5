#include "scan/scan_json.h"

namespace fm::scan {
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

nlohmann::ordered_json fit_to_json(const ssm::ShapeFit& fit) {
  nlohmann::ordered_json j;
  j["rms_mm"] = fit.rms_m * 1e3;
  j["inlier_share"] = fit.inlier_share;
  j["iterations"] = fit.iterations;
  j["scale"] = fit.T_target_model.scale;
  j["shape_sd"] = fit.shape_sd;            // the trust rule's span test (ssm::TrustLimits)
  j["modes_at_limit"] = fit.modes_at_limit;
  nlohmann::ordered_json conf, proj;
  for (std::size_t k = 0; k < 4; ++k) {
    conf[kLandmarkNames[k]] = fit.confidence[k];
    proj[kLandmarkNames[k]] = fit.projection_distance_m[k] * 1e3;
  }
  j["confidence"] = conf;
  j["projection_mm"] = proj;
  nlohmann::ordered_json geo;
  for (std::size_t k = 0; k < 4; ++k) geo[kLandmarkNames[k]] = fit.on_geometry[k];
  j["on_geometry"] = geo;  // found on the scan's own geometry, not only projected from the model
  j["eye_dome_mm"] = {{"left_eye", fit.eye_dome_m[0] * 1e3}, {"right_eye", fit.eye_dome_m[1] * 1e3}};
  j["eye_bridge_mm"] = fit.eye_bridge_m * 1e3;
  nlohmann::ordered_json refine;
  for (std::size_t k = 0; k < 4; ++k) refine[kLandmarkNames[k]] = fit.refinement_m[k] * 1e3;
  j["refinement_mm"] = refine;  // how far the scan's geometry moved each landmark from the registered model's
  if (fit.nonrigid) {
    j["nonrigid"] = {{"rms_mm", fit.nonrigid_rms_m * 1e3}, {"inlier_share", fit.nonrigid_inlier_share}};
  } else {
    j["nonrigid"] = nullptr;
  }
  j["landmarks"] = landmarks_to_json_object(fit.on_target);
  return j;
}

nlohmann::ordered_json landmarks_to_json_object(const FaceLandmarks& lm) {
  return {{"left_eye", point(lm.left_eye)}, {"right_eye", point(lm.right_eye)}, {"nose_tip", point(lm.nose_tip)},
          {"chin", point(lm.chin)}};
}

nlohmann::ordered_json quality_to_json(const FrameSummary& frames, const ScanVerdict& v) {
  nlohmann::ordered_json q;
  q["frames_total"] = frames.total;
  q["frames_fused"] = frames.fused;
  q["frames_lost"] = frames.lost;
  q["frames_without_head"] = frames.without_head;
  if (v.fit) q["fit"] = fit_to_json(*v.fit);
  q["trusted"] = v.trusted;
  q["reasons"] = v.reasons;
  q["ab_trusted"] = v.ab_trusted;
  if (!v.ab_reason.empty()) q["ab_reason"] = v.ab_reason;
  return q;
}

nlohmann::ordered_json verdict_to_json(const FrameSummary& frames, const ScanVerdict& v, const MeasurementParams& p) {
  if (!v.trusted || !v.measurements || !v.fit) return nlohmann::ordered_json{{"quality", quality_to_json(frames, v)}};
  auto j = measurements_to_json(*v.measurements, p);
  j["landmarks_fitted"] = landmarks_to_json_object(v.fit->on_target);
  j["quality"] = quality_to_json(frames, v);
  return j;
}

}  // namespace fm::scan
