// The trust rule (algo/ssm/fit_trust.h) as the pure function it is: each doubt alone, at and
// just past its limit, in the documented order, with its text.
#include "algo/ssm/fit_trust.h"

#include <array>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include <gtest/gtest.h>

namespace fm::ssm {
namespace {

// A fit that every limit trusts.
ShapeFit good_fit() {
  ShapeFit f;
  f.rms_m = 0.001;
  f.inlier_share = 0.9;
  f.shape_sd = 1.0;
  f.modes_at_limit = 0;
  f.projected = {true, true, true, true};
  f.confidence = {0.8, 0.8, 0.8, 0.8};
  return f;
}

TEST(FitTrust, AGoodFitHasNoDoubt) { EXPECT_TRUE(assess_fit(good_fit()).empty()); }

TEST(FitTrust, LimitsAreInclusive) {
  const TrustLimits L;
  ShapeFit f = good_fit();
  f.rms_m = L.max_rms_m;
  f.inlier_share = L.min_inlier_share;
  f.shape_sd = L.max_shape_sd;
  f.modes_at_limit = L.max_modes_at_limit;
  f.confidence = {L.min_confidence, L.min_confidence, L.min_confidence, L.min_confidence};
  EXPECT_TRUE(assess_fit(f, L).empty());
}

TEST(FitTrust, OutsideTheSpanIsRefusedEvenWhenTheSurfaceFits) {
  ShapeFit f = good_fit();
  f.shape_sd = 2.1;  // a foreign face's figures (issue 14): the surface fits, the shape is off
  auto d = assess_fit(f);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].kind, DoubtKind::kShapeSd);
  EXPECT_EQ(d[0].text(), "the face lies outside the shape model's span (shape 2.10 sd rms > 1.70)");

  f = good_fit();
  f.modes_at_limit = 6;
  d = assess_fit(f);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].kind, DoubtKind::kModesAtLimit);
  EXPECT_EQ(d[0].text(), "the face lies outside the shape model's span (6 shape modes at their limit > 5)");
}

TEST(FitTrust, DoubtsComeInTheDocumentedOrder) {
  ShapeFit f;
  f.rms_m = 0.003;
  f.inlier_share = 0.2;
  f.shape_sd = 2.5;
  f.modes_at_limit = 20;
  f.projected = {false, true, true, true};
  f.confidence = {0.0, 0.13, 0.02, 0.9};
  const auto d = assess_fit(f);
  ASSERT_EQ(d.size(), 7u);
  EXPECT_EQ(d[0].text(), "model fit residual 3.00 mm > 2.00 mm");
  EXPECT_EQ(d[1].text(), "only 20 % of the model's face region found the mesh (< 45 %)");
  EXPECT_EQ(d[2].kind, DoubtKind::kShapeSd);
  EXPECT_EQ(d[3].kind, DoubtKind::kModesAtLimit);
  EXPECT_EQ(d[4].text(), "left_eye is off the mesh");
  EXPECT_EQ(d[5].text(), "right_eye confidence 0.13 < 0.30");
  EXPECT_EQ(d[6].text(), "nose_tip confidence 0.02 < 0.30");
}

// A face found on its own geometry (all four landmarks on_geometry), in the model frame
// (x to the subject's left, y up): eyes 62 mm apart, 45 mm above the nose tip, chin 65 mm below.
ShapeFit found_face() {
  ShapeFit f = good_fit();
  f.on_geometry = {true, true, true, true};
  f.on_target = {Vec3(0.031, 0.045, 0.07), Vec3(-0.031, 0.045, 0.07), Vec3(0.0, 0.0, 0.1), Vec3(0.0, -0.065, 0.08)};
  f.eye_dome_m = {0.0008, 0.0009};  // corneas seen on a scan
  f.eye_bridge_m = 0.02;            // behind the nasal bridge
  return f;
}

TEST(FitTrust, AFaceFoundOnItsOwnGeometryIsMeasuredOutsideTheSpan) {
  ShapeFit f = found_face();
  f.shape_sd = 2.5;  // the foreign heads' figures (issue 14)
  f.modes_at_limit = 20;
  f.confidence = {0.1, 0.2, 0.05, 0.25};
  EXPECT_TRUE(assess_fit(f).empty());
  // One landmark only projected from the model: the span (and confidence) doubts are back.
  f.on_geometry[1] = false;
  const auto d = assess_fit(f);
  ASSERT_EQ(d.size(), 6u);
  EXPECT_EQ(d[0].kind, DoubtKind::kShapeSd);
  EXPECT_EQ(d[1].kind, DoubtKind::kModesAtLimit);
  EXPECT_EQ(d[2].kind, DoubtKind::kLandmarkConfidence);
  // Without the override, the span rules as before.
  TrustLimits strict;
  strict.geometry_overrides_span = false;
  f.on_geometry[1] = true;
  EXPECT_EQ(assess_fit(f, strict).size(), 6u);
}

TEST(FitTrust, LandmarksThatDoNotFormAFaceAreRefused) {
  const TrustLimits L;
  auto one = [&](const ShapeFit& f) -> std::string {  // the only doubt, an anatomy or eye-dome one
    const auto d = assess_fit(f, L);
    if (d.size() != 1 || (d[0].kind != DoubtKind::kAnatomy && d[0].kind != DoubtKind::kEyeDome)) {
      return "not one anatomy doubt but " + std::to_string(d.size());
    }
    return d[0].text();
  };
  ShapeFit f = found_face();
  f.on_target.left_eye.y() += 0.0085;  // one eye on the brow: 8.5 mm higher than the other
  EXPECT_EQ(one(f), "the landmarks found on the scan do not form a face: eye level difference 8.5 mm (limit 8.0 mm)");
  f = found_face();
  f.on_target.left_eye.y() += 0.0079;  // just within
  EXPECT_TRUE(assess_fit(f, L).empty());
  f = found_face();
  f.on_target.left_eye.x() = f.on_target.right_eye.x() + 0.044;  // D_eye 44 mm, both on the right side
  auto d = assess_fit(f, L);
  ASSERT_GE(d.size(), 2u);
  EXPECT_EQ(d[0].text(), "the landmarks found on the scan do not form a face: D_eye 44.0 mm (limit 45.0 mm)");
  f = found_face();
  f.on_target.left_eye.x() += 0.01;
  f.on_target.right_eye.x() += 0.01;  // both eyes shifted 10 mm: not centred on the nose
  EXPECT_EQ(one(f), "the landmarks found on the scan do not form a face: eyes off the nose's midline 10.0 mm (limit 8.0 mm)");
  f = found_face();
  f.on_target.chin = Vec3(0.0, -0.025, 0.09);  // a lip taken for the chin, 25 mm below the nose
  EXPECT_EQ(one(f), "the landmarks found on the scan do not form a face: chin below the nose tip 25.0 mm (limit 30.0 mm)");
  // Domes that are not a pair of eyes (issue 14: foreign head 20, trusted with its eyes 3.5-5.2 mm
  // off before this test): one sharper than a cornea, two unlike each other; one too flat for
  // the finder. At the limits (the right eyes' spread plus 2.5 sd of read noise): trusted.
  f = found_face();
  f.eye_dome_m = {0.0009, 0.0019};
  d = assess_fit(f, L);
  ASSERT_EQ(d.size(), 2u);
  EXPECT_EQ(d[0].text(), "the eyes found are not a pair of eyes' domes: right eye's dome 1.90 mm (limit 1.60 mm)");
  EXPECT_EQ(d[1].text(), "the eyes found are not a pair of eyes' domes: the domes' difference 1.00 mm (limit 0.80 mm)");
  f.eye_dome_m = {0.0005, 0.00135};
  EXPECT_EQ(one(f), "the eyes found are not a pair of eyes' domes: the domes' difference 0.85 mm (limit 0.80 mm)");
  f.eye_dome_m = {0.0003, 0.0006};
  EXPECT_EQ(one(f), "the eyes found are not a pair of eyes' domes: left eye's dome 0.30 mm (limit 0.35 mm)");
  f.eye_dome_m = {0.00036, 0.00115};  // just within each limit
  EXPECT_TRUE(assess_fit(f, L).empty());
  f.eye_dome_m = {0.00159, 0.00159};
  EXPECT_TRUE(assess_fit(f, L).empty());
  // Right eyes that the limits before (0.45-1.3 mm, 0.4 mm apart) refused: foreign 9 and 37
  // (one dome 0.42-0.45 mm, 0.54-0.55 mm apart), 31 (1.31 mm), all with their eyes within 1.2 mm.
  for (const std::array<double, 2>& e : {std::array<double, 2>{0.000445, 0.000982}, {0.000423, 0.000969}, {0.001087, 0.001314}}) {
    f.eye_dome_m = e;
    EXPECT_TRUE(assess_fit(f, L).empty()) << e[0] << " " << e[1];
  }
  // Domes with no nasal bridge in front of them (issue 14: glasses frames' rims, brows: foreign
  // scans 25 and 30 trusted with their eyes 22-24 mm off before this test). At the limit: trusted.
  f = found_face();
  f.eye_bridge_m = 0.0007;
  EXPECT_EQ(one(f), "the landmarks found on the scan do not form a face: nasal bridge in front of the eyes 0.7 mm (limit 10.0 mm)");
  f.eye_bridge_m = L.min_eye_bridge_m;
  EXPECT_TRUE(assess_fit(f, L).empty());
  // The frame is the fit's: a head turned 30 degrees about y is the same face.
  f = found_face();
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.5236, Vec3::UnitY()).toRotationMatrix();
  f.T_target_model.R = R;
  for (Vec3* p : {&f.on_target.left_eye, &f.on_target.right_eye, &f.on_target.nose_tip, &f.on_target.chin}) *p = R * *p;
  f.shape_sd = 2.5;
  EXPECT_TRUE(assess_fit(f, L).empty());
}

// Of the fitted starts (largest inlier share first), the first found on the scan's own geometry
// and trusted: a start with the model's nose on the chin has the larger share but its eyes on
// the nose (no domes there) and the span's doubts; the start on the nose is the face.
TEST(FitTrust, TheStartFoundOnTheGeometryAndTrustedIsChosen) {
  ShapeFit on_chin = good_fit();
  on_chin.inlier_share = 0.81;
  on_chin.shape_sd = 2.7;
  on_chin.modes_at_limit = 29;
  on_chin.on_geometry = {false, false, true, true};
  ShapeFit on_nose = found_face();
  on_nose.inlier_share = 0.75;
  on_nose.shape_sd = 2.6;
  on_nose.modes_at_limit = 23;
  ASSERT_FALSE(assess_fit(on_chin).empty());
  ASSERT_TRUE(assess_fit(on_nose).empty());
  EXPECT_FALSE(found_and_trusted(on_chin));
  EXPECT_TRUE(found_and_trusted(on_nose));
  const std::vector<ShapeFit> fits{on_chin, on_nose};
  EXPECT_EQ(choose_start(fits), 1u);
  // The best share wins when it is itself found and trusted, or when no start is.
  const std::vector<ShapeFit> both_found{on_nose, found_face()};
  EXPECT_EQ(choose_start(both_found), 0u);
  ShapeFit no_domes = on_nose;
  no_domes.eye_dome_m = {0.0002, 0.0009};  // a found pair that is not two eyes' domes: a doubt
  const std::vector<ShapeFit> none{on_chin, no_domes};
  EXPECT_EQ(choose_start(none), 0u);
  // Eyes from the model's rows are never preferred, however good the rest: nothing on the
  // surface vouches for them.
  ShapeFit model_eyes = good_fit();
  model_eyes.inlier_share = 0.7;
  model_eyes.on_geometry = {false, false, true, true};
  ASSERT_TRUE(assess_fit(model_eyes).empty());
  EXPECT_FALSE(found_and_trusted(model_eyes));
  const std::vector<ShapeFit> model{on_chin, model_eyes};
  EXPECT_EQ(choose_start(model), 0u);
  EXPECT_EQ(choose_start(std::vector<ShapeFit>{}), 0u);
}

}  // namespace
}  // namespace fm::ssm
