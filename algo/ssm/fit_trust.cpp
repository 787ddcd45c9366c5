#include "algo/ssm/fit_trust.h"

#include <array>
#include <cstdio>

namespace fm::ssm {

const char* landmark_name(std::int32_t j) noexcept {
  static constexpr std::array<const char*, 4> kNames{"left_eye", "right_eye", "nose_tip", "chin"};
  return j >= 0 && j < 4 ? kNames[static_cast<std::size_t>(j)] : "?";
}

std::string FitDoubt::text() const {
  char buf[160];
  switch (kind) {
    case DoubtKind::kResidual:
      std::snprintf(buf, sizeof buf, "model fit residual %.2f mm > %.2f mm", value * 1e3, limit * 1e3);
      break;
    case DoubtKind::kInlierShare:
      std::snprintf(buf, sizeof buf, "only %.0f %% of the model's face region found the mesh (< %.0f %%)", 100 * value,
                    100 * limit);
      break;
    case DoubtKind::kShapeSd:
      std::snprintf(buf, sizeof buf, "the face lies outside the shape model's span (shape %.2f sd rms > %.2f)", value, limit);
      break;
    case DoubtKind::kModesAtLimit:
      std::snprintf(buf, sizeof buf, "the face lies outside the shape model's span (%.0f shape modes at their limit > %.0f)",
                    value, limit);
      break;
    case DoubtKind::kLandmarkOffMesh:
      std::snprintf(buf, sizeof buf, "%s is off the mesh", landmark_name(landmark));
      break;
    case DoubtKind::kAnatomy:
      std::snprintf(buf, sizeof buf, "the landmarks found on the scan do not form a face: %s %.1f mm (limit %.1f mm)", what,
                    value * 1e3, limit * 1e3);
      break;
    case DoubtKind::kEyeDome:
      std::snprintf(buf, sizeof buf, "the eyes found are not a pair of eyes' domes: %s %.2f mm (limit %.2f mm)", what,
                    value * 1e3, limit * 1e3);
      break;
    case DoubtKind::kLandmarkConfidence:
      std::snprintf(buf, sizeof buf, "%s confidence %.2f < %.2f", landmark_name(landmark), value, limit);
      break;
  }
  return buf;
}

namespace {

bool all_on_geometry(const ShapeFit& f) { return f.on_geometry[0] && f.on_geometry[1] && f.on_geometry[2] && f.on_geometry[3]; }

// The anatomy the four landmarks form (TrustLimits::geometry_overrides_span), in the fitted
// face frame; one doubt per failed test.
void anatomy_doubts(const ShapeFit& fit, const TrustLimits& L, std::vector<FitDoubt>& out) {
  const Eigen::Matrix3d& R = fit.T_target_model.R;
  const Vec3 x = R.col(0), y = R.col(1);
  const FaceLandmarks& a = fit.on_target;
  const Vec3 mid = 0.5 * (a.left_eye + a.right_eye);
  auto range = [&](const char* what, double v, double lo, double hi) {
    if (v < lo) out.push_back({DoubtKind::kAnatomy, -1, v, lo, what});
    else if (v > hi) out.push_back({DoubtKind::kAnatomy, -1, v, hi, what});
  };
  range("D_eye", (a.left_eye - a.right_eye).norm(), L.min_d_eye_m, L.max_d_eye_m);
  range("eye level difference", std::abs(y.dot(a.left_eye - a.right_eye)), 0.0, L.max_eye_level_m);
  range("left eye beside the nose", x.dot(a.left_eye - a.nose_tip), 0.0, 1.0);
  range("right eye beside the nose", -x.dot(a.right_eye - a.nose_tip), 0.0, 1.0);
  range("eyes off the nose's midline", std::abs(x.dot(mid - a.nose_tip)), 0.0, L.max_eye_centring_m);
  range("eyes above the nose tip", y.dot(mid - a.nose_tip), L.min_eyes_above_nose_m, L.max_eyes_above_nose_m);
  range("chin below the nose tip", y.dot(a.nose_tip - a.chin), L.min_chin_below_nose_m, L.max_chin_below_nose_m);
  auto dome = [&](const char* what, double v, double lo, double hi) {
    if (v < lo) out.push_back({DoubtKind::kEyeDome, -1, v, lo, what});
    else if (v > hi) out.push_back({DoubtKind::kEyeDome, -1, v, hi, what});
  };
  dome("left eye's dome", fit.eye_dome_m[0], L.min_eye_dome_m, L.max_eye_dome_m);
  dome("right eye's dome", fit.eye_dome_m[1], L.min_eye_dome_m, L.max_eye_dome_m);
  dome("the domes' difference", std::abs(fit.eye_dome_m[0] - fit.eye_dome_m[1]), 0.0, L.max_eye_dome_difference_m);
  range("nasal bridge in front of the eyes", fit.eye_bridge_m, L.min_eye_bridge_m, 1.0);
}

}  // namespace

std::vector<FitDoubt> assess_fit(const ShapeFit& fit, const TrustLimits& limits) {
  std::vector<FitDoubt> out;
  out.reserve(16);  // at most 2 + 10 (or 2) + 4 doubts (and no false -Wstringop-overflow of g++ 12 on growth)
  if (fit.rms_m > limits.max_rms_m) out.push_back({DoubtKind::kResidual, -1, fit.rms_m, limits.max_rms_m});
  if (fit.inlier_share < limits.min_inlier_share) {
    out.push_back({DoubtKind::kInlierShare, -1, fit.inlier_share, limits.min_inlier_share});
  }
  // All four landmarks found on the scan's own geometry: the model is then only their prior.
  const bool model_is_prior = limits.geometry_overrides_span && all_on_geometry(fit);
  if (model_is_prior) {
    anatomy_doubts(fit, limits, out);
  } else {
    if (fit.shape_sd > limits.max_shape_sd) out.push_back({DoubtKind::kShapeSd, -1, fit.shape_sd, limits.max_shape_sd});
    if (fit.modes_at_limit > limits.max_modes_at_limit) {
      out.push_back({DoubtKind::kModesAtLimit, -1, static_cast<double>(fit.modes_at_limit),
                     static_cast<double>(limits.max_modes_at_limit)});
    }
  }
  for (std::int32_t j = 0; j < 4; ++j) {
    const auto k = static_cast<std::size_t>(j);
    if (!fit.projected[k]) {
      out.push_back({DoubtKind::kLandmarkOffMesh, j, 0.0, 0.0});
    } else if (!model_is_prior && fit.confidence[k] < limits.min_confidence) {
      out.push_back({DoubtKind::kLandmarkConfidence, j, fit.confidence[k], limits.min_confidence});
    }
  }
  return out;
}

bool found_and_trusted(const ShapeFit& f, const TrustLimits& limits) {
  return all_on_geometry(f) && assess_fit(f, limits).empty();
}

std::size_t choose_start(std::span<const ShapeFit> fits, const TrustLimits& limits) {
  for (std::size_t k = 0; k < fits.size(); ++k) {
    if (found_and_trusted(fits[k], limits)) return k;
  }
  return 0;
}

}  // namespace fm::ssm
