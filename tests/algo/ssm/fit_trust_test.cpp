// The trust rule (algo/ssm/fit_trust.h) as the pure function it is: each doubt alone, at and
// just past its limit, in the documented order, with its text.
#include "algo/ssm/fit_trust.h"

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
  f.modes_at_limit = 4;
  d = assess_fit(f);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].kind, DoubtKind::kModesAtLimit);
  EXPECT_EQ(d[0].text(), "the face lies outside the shape model's span (4 shape modes at their limit > 3)");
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

}  // namespace
}  // namespace fm::ssm
