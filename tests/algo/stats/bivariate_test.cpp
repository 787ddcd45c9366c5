// Pearson, Spearman and ICC against R's cor.test and psych::ICC(lmer = FALSE).
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "algo/stats/correlation.h"
#include "algo/stats/icc.h"
#include "tests/algo/stats/reference_data.h"

namespace fm::stats {
namespace {

using testing::near_rel;
using testing::rv;

const std::vector<std::string> kFeatures{"morpho_e", "morpho_g", "annuli", "ab"};
const std::vector<std::string> kOutcomes{"weight", "bmi", "waist", "hip", "neck", "fat_mass"};

TEST(StatsCorrelation, PearsonAndSpearmanMatchR) {
  const auto t = testing::read_table("face.csv");
  for (const auto& f : kFeatures)
    for (const auto& o : kOutcomes) {
      const std::string k = "face/pearson/" + f + "/" + o;
      auto c = pearson(t.column(f), t.column(o));
      ASSERT_TRUE(c.ok());
      EXPECT_TRUE(near_rel(k + "/r", c->r, rv(k + "/r"), 1e-12));
      EXPECT_TRUE(near_rel(k + "/t", c->t, rv(k + "/t"), 1e-10));
      EXPECT_TRUE(near_rel(k + "/p", c->p, rv(k + "/p"), 1e-9));
      EXPECT_TRUE(near_rel(k + "/ci_low", c->ci_low, rv(k + "/ci_low"), 1e-10));
      EXPECT_TRUE(near_rel(k + "/ci_high", c->ci_high, rv(k + "/ci_high"), 1e-10));
      const std::string ks = "face/spearman/" + f + "/" + o;
      auto s = spearman(t.column(f), t.column(o));
      ASSERT_TRUE(s.ok());
      EXPECT_TRUE(near_rel(ks + "/rho", s->rho, rv(ks + "/rho"), 1e-12));
      EXPECT_TRUE(near_rel(ks + "/spearman_p", s->p, rv(ks + "/p"), 1e-9));
    }
}

TEST(StatsCorrelation, TiesAndMissingLikeR) {
  const auto t = testing::read_table("hs.csv");
  const Eigen::VectorXd x1 = t.column("x1"), grade = t.column("grade"), age = t.column("ageyr");
  std::vector<double> a, b;
  for (Eigen::Index i = 0; i < x1.size(); ++i)
    if (!std::isnan(grade[i])) { a.push_back(x1[i]); b.push_back(grade[i]); }
  auto c = pearson(Eigen::Map<Eigen::VectorXd>(a.data(), static_cast<Eigen::Index>(a.size())),
                   Eigen::Map<Eigen::VectorXd>(b.data(), static_cast<Eigen::Index>(b.size())));
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(c->n, static_cast<int>(rv("hs/pearson/x1/grade/n")));
  EXPECT_TRUE(near_rel("hs/r", c->r, rv("hs/pearson/x1/grade/r"), 1e-12));
  EXPECT_TRUE(near_rel("hs/p", c->p, rv("hs/pearson/x1/grade/p"), 1e-9));
  auto s = spearman(x1, age);
  ASSERT_TRUE(s.ok());
  EXPECT_TRUE(s->ties);
  EXPECT_TRUE(near_rel("hs/rho", s->rho, rv("hs/spearman/x1/ageyr/rho"), 1e-12));
  EXPECT_TRUE(near_rel("hs/spearman_p", s->p, rv("hs/spearman/x1/ageyr/p"), 1e-9));
}

TEST(StatsCorrelation, RefusesDegenerateInput) {
  EXPECT_FALSE(pearson(Eigen::VectorXd::LinSpaced(2, 0, 1), Eigen::VectorXd::LinSpaced(2, 0, 1)).ok());
  EXPECT_FALSE(pearson(Eigen::VectorXd::Constant(5, 1.0), Eigen::VectorXd::LinSpaced(5, 0, 1)).ok());
}

void check_icc(const std::string& prefix, const IccResult& r, bool with_df) {
  for (std::size_t i = 0; i < 6; ++i) {
    const std::string k = prefix + kIccNames[i];
    const IccForm& f = r.forms[i];
    EXPECT_TRUE(near_rel(k + "/icc_value", f.value, rv(k + "/value"), 1e-12));
    EXPECT_TRUE(near_rel(k + "/icc_f", f.f, rv(k + "/f"), 1e-12));
    EXPECT_TRUE(near_rel(k + "/icc_p", f.p, rv(k + "/p"), 1e-9));
    EXPECT_TRUE(near_rel(k + "/icc_lower", f.lower, rv(k + "/lower"), 1e-9));
    EXPECT_TRUE(near_rel(k + "/icc_upper", f.upper, rv(k + "/upper"), 1e-9));
    if (with_df) {
      EXPECT_EQ(f.df1, rv(k + "/df1"));
      EXPECT_EQ(f.df2, rv(k + "/df2"));
    }
  }
}

TEST(StatsIcc, TwoScannersMatchPsych) {
  const auto t = testing::read_table("face.csv");
  for (const auto& f : kFeatures) {
    Eigen::MatrixXd m(static_cast<Eigen::Index>(t.rows.size()), 2);
    m << t.column(f), t.column(f + "_2");
    auto r = icc(m);
    ASSERT_TRUE(r.ok());
    check_icc("face/icc/" + f + "/", *r, true);
  }
}

TEST(StatsIcc, ThreeRatersMatchPsych) {
  const auto t = testing::read_table("face.csv");
  Eigen::MatrixXd m(static_cast<Eigen::Index>(t.rows.size()), 3);
  m << t.column("morpho_e"), t.column("morpho_e_2"), t.column("morpho_g");
  auto r = icc(m);
  ASSERT_TRUE(r.ok());
  check_icc("face/icc3raters/", *r, false);
}

TEST(StatsIcc, RefusesPerfectAgreement) {
  Eigen::MatrixXd m(4, 2);
  m << 1, 1, 2, 2, 3, 3, 4, 4;
  EXPECT_FALSE(icc(m).ok());
}

}  // namespace
}  // namespace fm::stats
