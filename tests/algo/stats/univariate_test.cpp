// Descriptives, Kolmogorov-Smirnov (exact, asymptotic, Lilliefors) and Shapiro-Wilk against R.
#include <string>

#include <gtest/gtest.h>

#include "algo/stats/descriptives.h"
#include "algo/stats/ks_test.h"
#include "algo/stats/shapiro_wilk.h"
#include "tests/algo/stats/reference_data.h"

namespace fm::stats {
namespace {

using testing::near_rel;
using testing::rv;

void check_univariate(const std::string& prefix, const Eigen::VectorXd& x) {
  const Descriptives d = describe(x);
  EXPECT_EQ(d.n, static_cast<int>(rv(prefix + "/n")));
  EXPECT_TRUE(near_rel(prefix + "/mean", d.mean, rv(prefix + "/mean"), 1e-12));
  EXPECT_TRUE(near_rel(prefix + "/sd", d.sd, rv(prefix + "/sd"), 1e-12));
  EXPECT_TRUE(near_rel(prefix + "/min", d.min, rv(prefix + "/min"), 0.0));
  EXPECT_TRUE(near_rel(prefix + "/max", d.max, rv(prefix + "/max"), 0.0));
  auto ks = ks_normal(x);
  ASSERT_TRUE(ks.ok()) << ks.error().message;
  EXPECT_TRUE(near_rel(prefix + "/ks_d", ks->d, rv(prefix + "/ks_d"), 1e-10));
  EXPECT_TRUE(near_rel(prefix + "/ks_p_exact", ks->p_exact, rv(prefix + "/ks_p_exact"), 1e-8));
  // Full series against R's C routine run to tol 1e-16, and against ks.test's own value, which
  // stops the series at tol 1e-6 (relative differences up to ~1e-6 on these data).
  EXPECT_TRUE(near_rel(prefix + "/ks_p_asymptotic_full", ks->p_asymptotic, rv(prefix + "/ks_p_asymptotic_full"), 1e-10));
  EXPECT_TRUE(near_rel(prefix + "/ks_p_asymptotic", ks->p_asymptotic, rv(prefix + "/ks_p_asymptotic"), 1e-6));
  if (d.n > 4) { EXPECT_TRUE(near_rel(prefix + "/lillie_p", ks->p_lilliefors, rv(prefix + "/lillie_p"), 1e-8)); }
  auto sw = shapiro_wilk(x);
  ASSERT_TRUE(sw.ok()) << sw.error().message;
  EXPECT_TRUE(near_rel(prefix + "/sw_w", sw->w, rv(prefix + "/sw_w"), 1e-10));
  EXPECT_TRUE(near_rel(prefix + "/sw_p", sw->p, rv(prefix + "/sw_p"), 1e-7));
}

TEST(StatsUnivariate, FaceDataMatchesR) {
  const auto t = testing::read_table("face.csv");
  for (const auto& name : t.names) check_univariate("face/" + name, t.column(name));
}

TEST(StatsUnivariate, HolzingerSwinefordMatchesR) {  // many ties: exact and asymptotic both used
  const auto t = testing::read_table("hs.csv");
  for (const char* v : {"x1", "x2", "x3", "x4", "x5", "x6", "x7", "x8", "x9"}) {
    check_univariate(std::string("hs/") + v, t.column(v));
  }
}

TEST(StatsUnivariate, SmallSamplesMatchR) {  // Royston's n = 3 exact p and the n <= 11 branch
  const auto x = testing::read_table("face.csv").column("morpho_e");
  for (int k : {3, 4, 5, 7, 11, 12}) check_univariate("face_head" + std::to_string(k) + "/morpho_e", x.head(k));
}

TEST(StatsUnivariate, RefusesDegenerateSamples) {
  EXPECT_FALSE(ks_normal(Eigen::VectorXd::Constant(10, 2.0)).ok());
  EXPECT_FALSE(shapiro_wilk(Eigen::VectorXd::Constant(10, 2.0)).ok());
  EXPECT_FALSE(shapiro_wilk(Eigen::VectorXd::LinSpaced(2, 0.0, 1.0)).ok());
}

}  // namespace
}  // namespace fm::stats
