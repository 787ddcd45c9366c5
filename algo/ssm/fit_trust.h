// When a landmark fit can be trusted (issue 14, point 3): the rule that `landmarks`, `scan` and
// the daemon apply to a ShapeFit before its landmarks are used, as a pure function of the fit
// and a limits struct, so that one rule is calibrated and tested once.
//
// A doubt is one reason not to trust the fit: the residual of the fit, the share of the
// model's face region that found the scan, a fitted shape outside the model's span (too far
// from its mean, or too many modes at their limit), a landmark off the mesh or with a low
// confidence.
// Empty = trusted.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "algo/ssm/fit_shape_model.h"

namespace fm::ssm {

struct TrustLimits {
  double max_rms_m = 0.002;          // the scan is not a face like the model's, or the fit is off
  double min_inlier_share = 0.45;    // too little of the model's face region found the scan
  double min_confidence = 0.3;       // a landmark's neighbourhood did not fit
  // A face outside the model's span (issue 14): the fit follows its surface (rms, inliers and
  // confidences look fine) by driving modes to their +-max_b_sd limit, and its landmark rows --
  // the eyes above all, which the scan's geometry does not refine -- go wherever that puts
  // them (measured on true meshes: eyes 10-20 mm off, D_eye up to 35 mm short, on faces with
  // 13-23 modes at the limit and 2.0-2.5 sd rms; our own heads: 0-1 modes, 0.6-1.5 sd).
  // Modes: for a face of the training population z_k ~ N(0, 1), P(|z_k| >= 3) = 0.0027, so of
  // K = 39 modes more than 3 at the limit has P = 4e-6 (binomial). Shape rms: sqrt(chi2_K / K)
  // exceeds 1.7 with P = 4e-9 under that prior; the fitted shapes of our own heads spread more
  // than the prior says (up to 1.5, P = 1e-5), so the limit sits between the measured families.
  // So do their modes: over 226 fits of our family's reconstructions (subjects 1-20, every
  // variant of stops 37-39) those with 3-5 modes at the limit had both eyes within 1.5 mm
  // (subjects 12, 18; and `make demo`'s third week, 3 -> 4 modes once the scan covered the
  // scalp's strip), those with 6-9 (subjects 10, 12) up to 3.6 mm; a face outside the span has
  // 13 or more. So more than 5.
  std::int32_t max_modes_at_limit = 5;
  double max_shape_sd = 1.7;
  // The model as a prior, not the answer (issue 14, point 2): when all four landmarks were
  // found on the scan's own geometry (ShapeFit::on_geometry: the eyes' domes, the nose's
  // extremum, the chin on the profile), a shape outside the model's span no longer makes them
  // guesses, and the span doubts give way to a test of the anatomy they form, in the fitted
  // face frame (x to the subject's left, y up): the eyes 45-85 mm apart (adult inter-pupillary
  // distances are 52-78 mm), level within 8 mm, either side of the nose tip's mid-sagittal
  // plane and centred on it within 8 mm, 15-80 mm above the nose tip; the chin 30-120 mm below
  // it. The landmarks' confidences (how well the model's neighbourhood of each fits) are not
  // doubts then either: on the 16 true foreign heads they refused 4 faces whose eyes were found
  // within 1.4 mm. A scan whose eyes are not both domes keeps the span and confidence doubts.
  bool geometry_overrides_span = true;
  double min_d_eye_m = 0.045, max_d_eye_m = 0.085;
  double max_eye_level_m = 0.008, max_eye_centring_m = 0.008;
  double min_eyes_above_nose_m = 0.015, max_eyes_above_nose_m = 0.080;
  double min_chin_below_nose_m = 0.030, max_chin_below_nose_m = 0.120;
  // The eyes found must also be an eye's domes, alike on both sides (ShapeFit::eye_dome_m: the
  // least fall of the dome's rays at FitParams::eye_dome_scale_m = 4 mm). A sphere of radius R
  // falls by about s^2 / 2R there: a cornea (R 7.2-8.4 mm) 1.0-1.1 mm, an eyeball under its lid
  // (R 12-14 mm) 0.57-0.67 mm, less the reconstruction's smoothing. The limits are the right
  // eyes' spread plus their read noise, measured on the foreign scans of seeds 1-57 through five
  // variants of the pipeline (stop 38): 1219 readings of eyes found within 3 mm ran 0.36-1.40 mm,
  // a dome read with a scan-to-scan sd of 0.081 mm and the two eyes' difference with 0.124 mm,
  // the heads' own mean differences reached 0.51 mm. So at most 1.6 mm (1.40 + 2.5 sd), the two
  // within 0.8 mm (0.51 + 2.5 sd), and no floor above the finder's own (eye_min_dome_m, 0.35 mm):
  // the 25 readings of eyes found 8-26 mm off lay within the same 0.44-1.31 mm, and the anatomy
  // and bridge tests refused those scans. The limits before (0.45-1.3 mm, 0.4 mm apart, set on
  // six trusted heads when foreign heads 19 and 20 were trusted with domes of 0.38 / 0.53 and
  // 0.90 / 1.90 mm and their eyes 3.5-5.2 mm off) refused 17 scans in those runs, every one
  // with its eyes within 1.9 mm, and no wrong one. A pair like head 20's is still refused.
  double min_eye_dome_m = 0.00035, max_eye_dome_m = 0.0016, max_eye_dome_difference_m = 0.0008;
  // And the eyes lie in their sockets, behind the nasal bridge (ShapeFit::eye_bridge_m): the
  // front-most surface halfway between them is in front of them by the depth of the bridge
  // over the corneas, measured 13.8-33.0 mm on the reconstructions of 37 foreign and 5 of our
  // heads at their true eye landmarks (16.1 mm and more but one). Two domes on the brows, or on the cheekbones beside a
  // lower nose, have no bridge in front of them: 0.7-4.8 mm on the foreign scans where the
  // finder took such a pair (seeds 25, 30, 6, 35, 37; eyes 15-24 mm off).
  double min_eye_bridge_m = 0.010;
};

enum class DoubtKind : std::uint8_t {
  kResidual,
  kInlierShare,
  kShapeSd,        // outside the model's span: shape rms in sd
  kModesAtLimit,    // outside the model's span: modes at +-max_b_sd
  kLandmarkOffMesh,
  kLandmarkConfidence,
  kAnatomy,         // the landmarks found on the scan do not form a face (value: which test, see text)
  kEyeDome,         // the eyes found are not an eye's domes, alike on both sides (what: which test)
};

struct FitDoubt {
  DoubtKind kind = DoubtKind::kResidual;
  std::int32_t landmark = -1;  // 0..3 (left_eye, right_eye, nose_tip, chin) for landmark doubts
  double value = 0.0, limit = 0.0;
  const char* what = "";       // kAnatomy: the test that failed
  std::string text() const;    // one short phrase, e.g. "left_eye confidence 0.13 < 0.30"
};

// The doubts about `fit` under `limits`, in a fixed order. Pure; allocates the vector.
std::vector<FitDoubt> assess_fit(const ShapeFit& fit, const TrustLimits& limits = {});

// Of the fitted starts (fit_shape_model_starts: largest inlier share first), the index of the
// first whose four landmarks were all found on the scan's own geometry (ShapeFit::on_geometry)
// and which has no doubt under `limits`; 0 if none has. The inlier share alone lets a start
// with the model's nose on a prominent chin win (its eyes land on the nose, 80-110 mm off, and
// the fit is refused), while the start on the nose finds eyes' domes, a bridge and a face's
// proportions on the scan. A fit whose eyes come from the model's rows is never preferred to
// the best share: nothing on the surface vouches for them. Pure.
std::size_t choose_start(std::span<const ShapeFit> fits, const TrustLimits& limits = {});

// Whether choose_start would take `fit`: its four landmarks found on the geometry, no doubt.
bool found_and_trusted(const ShapeFit& fit, const TrustLimits& limits = {});

// Name of landmark j in FaceLandmarks order.
const char* landmark_name(std::int32_t j) noexcept;

}  // namespace fm::ssm
