// CFA against lavaan 0.6-14: HolzingerSwineford1939 three-factor model and a one-factor face model.
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "algo/stats/cfa_fit.h"
#include "algo/stats/cfa_syntax.h"
#include "algo/stats/correlation.h"
#include "tests/algo/stats/reference_data.h"

namespace fm::stats {
namespace {

using testing::near_rel;
using testing::rv;

Eigen::MatrixXd model_data(const testing::Table& t, const CfaModel& m) {
  Eigen::MatrixXd d(static_cast<Eigen::Index>(t.rows.size()), static_cast<Eigen::Index>(m.observed.size()));
  for (std::size_t c = 0; c < m.observed.size(); ++c) d.col(static_cast<Eigen::Index>(c)) = t.column(m.observed[c]);
  return d;
}

// lavaan stops its optimiser (nlminb, rel.tol 1e-10 on F) with estimates good to ~1e-6 while F
// agrees to 1e-12 (our Fisher scoring runs to |grad| < 1e-12 and reaches a chi-square lower by
// ~2e-10). A relative error e in z moves a normal p-value by about z^2 e relatively, so p-values
// are held to 1e-6 * max(1, z^2): the same 1e-6 on the statistic they come from.
// lavaan also computes p = 2 * (1 - pnorm(|z|)), which cancels to ~2.2e-16 absolute; we use the
// upper tail directly, so tiny p-values are held to that absolute error as well.
double p_tol(double z, double p) { return 1e-6 * std::max(1.0, z * z) + 4.5e-16 / p; }

void check_cfa(const std::string& prefix, const std::string& syntax, const std::string& file,
               const std::vector<std::string>& outcomes) {
  auto model = parse_cfa_syntax(syntax);
  ASSERT_TRUE(model.ok()) << model.error().message;
  const auto t = testing::read_table(file);
  const Eigen::MatrixXd data = model_data(t, *model);
  auto fit = fit_cfa(*model, data);
  ASSERT_TRUE(fit.ok()) << fit.error().message;
  const std::string f = prefix + "/fit/";
  EXPECT_EQ(fit->n, static_cast<int>(rv(f + "ntotal")));
  EXPECT_EQ(fit->df, static_cast<int>(rv(f + "df")));
  EXPECT_TRUE(near_rel(f + "chi2", fit->chi2, rv(f + "chisq")));
  EXPECT_TRUE(near_rel(f + "chi2_p", fit->p_value, rv(f + "pvalue")));
  EXPECT_TRUE(near_rel(f + "fmin", fit->fmin, rv(f + "fmin")));
  EXPECT_TRUE(near_rel(f + "baseline_chi2", fit->baseline_chi2, rv(f + "baseline.chisq")));
  EXPECT_TRUE(near_rel(f + "cfi", fit->cfi, rv(f + "cfi")));
  EXPECT_TRUE(near_rel(f + "tli", fit->tli, rv(f + "tli")));
  EXPECT_TRUE(near_rel(f + "rmsea", fit->rmsea, rv(f + "rmsea")));
  EXPECT_TRUE(near_rel(f + "rmsea_ci_low", fit->rmsea_ci_low, rv(f + "rmsea.ci.lower")));
  EXPECT_TRUE(near_rel(f + "rmsea_ci_high", fit->rmsea_ci_high, rv(f + "rmsea.ci.upper")));
  EXPECT_TRUE(near_rel(f + "srmr", fit->srmr, rv(f + "srmr")));
  const auto& m = *model;
  for (std::size_t j = 0; j < m.factors.size(); ++j)
    for (std::size_t k = 0; k < m.indicators[j].size(); ++k) {
      const std::string key = prefix + "/par/" + m.factors[j] + "=~" + m.observed[static_cast<std::size_t>(m.indicators[j][k])];
      const CfaEstimate& e = fit->loadings[j][k];
      EXPECT_TRUE(near_rel(key + "/loading_est", e.est, rv(key + "/est")));
      EXPECT_TRUE(near_rel(key + "/std_all", e.std_all, rv(key + "/std_all")));
      if (k == 0) continue;
      EXPECT_TRUE(near_rel(key + "/loading_se", e.se, rv(key + "/se")));
      EXPECT_TRUE(near_rel(key + "/z", e.z, rv(key + "/z")));
      EXPECT_TRUE(near_rel(key + "/loading_p", e.p, rv(key + "/p"), p_tol(e.z, e.p)));
    }
  for (std::size_t i = 0; i < m.observed.size(); ++i) {
    const std::string key = prefix + "/par/" + m.observed[i] + "~~" + m.observed[i];
    const CfaEstimate& e = fit->residual_variances[i];
    EXPECT_TRUE(near_rel(key + "/resid_est", e.est, rv(key + "/est")));
    EXPECT_TRUE(near_rel(key + "/resid_se", e.se, rv(key + "/se")));
    EXPECT_TRUE(near_rel(key + "/resid_std_all", e.std_all, rv(key + "/std_all")));
  }
  for (std::size_t j = 0; j < m.factors.size(); ++j)
    for (std::size_t k = j; k < m.factors.size(); ++k) {
      const std::string key = prefix + "/par/" + m.factors[j] + "~~" + m.factors[k];
      const CfaEstimate& e = fit->factor_covariances[j][k];
      EXPECT_TRUE(near_rel(key + "/psi_est", e.est, rv(key + "/est")));
      EXPECT_TRUE(near_rel(key + "/psi_se", e.se, rv(key + "/se")));
      EXPECT_TRUE(near_rel(key + "/psi_p", e.p, rv(key + "/p"), p_tol(e.z, e.p)));
      EXPECT_TRUE(near_rel(key + "/psi_std_all", e.std_all, rv(key + "/std_all")));
    }
  const Eigen::MatrixXd scores = cfa_factor_scores(*fit, data);
  for (Eigen::Index r = 0; r < scores.rows(); ++r)
    for (std::size_t j = 0; j < m.factors.size(); ++j) {
      const std::string key = prefix + "/scores/" + std::to_string(r + 1) + "/" + m.factors[j];
      const double want = rv(key), got = scores(r, static_cast<Eigen::Index>(j));
      EXPECT_TRUE(near_rel(key + "/factor_score", want + std::copysign(std::max(1.0, std::fabs(want)), want) + (got - want),
                           want + std::copysign(std::max(1.0, std::fabs(want)), want), 1e-6));
    }
  for (std::size_t j = 0; j < m.factors.size(); ++j)
    for (const auto& o : outcomes) {
      const Eigen::VectorXd y = t.column(o);
      std::vector<double> a, b;
      for (Eigen::Index r = 0; r < y.size(); ++r)
        if (!std::isnan(y[r])) { a.push_back(scores(r, static_cast<Eigen::Index>(j))); b.push_back(y[r]); }
      auto c = pearson(Eigen::Map<Eigen::VectorXd>(a.data(), static_cast<Eigen::Index>(a.size())),
                       Eigen::Map<Eigen::VectorXd>(b.data(), static_cast<Eigen::Index>(b.size())));
      ASSERT_TRUE(c.ok());
      const std::string key = prefix + "/score_cor/" + m.factors[j] + "/" + o;
      EXPECT_TRUE(near_rel(key + "/score_r", c->r, rv(key + "/r")));
      EXPECT_TRUE(near_rel(key + "/score_p", c->p, rv(key + "/p"), p_tol(c->t, c->p)));
    }
}

TEST(StatsCfa, HolzingerSwinefordMatchesLavaan) {
  check_cfa("hs/cfa", "visual =~ x1 + x2 + x3; textual =~ x4 + x5 + x6; speed =~ x7 + x8 + x9", "hs.csv",
            {"ageyr", "grade"});
}

TEST(StatsCfa, OneFactorFaceModelMatchesLavaan) {
  check_cfa("face/cfa", "face =~ morpho_e + morpho_g + annuli + ab", "face.csv",
            {"weight", "bmi", "waist", "hip", "neck", "fat_mass"});
}

TEST(StatsCfaSyntax, ParsesLinesCommentsAndSemicolons) {
  auto m = parse_cfa_syntax("# two factors\n a =~ x1 + x2 +x3  # first\n\nb=~x4+x5+x6; \n");
  ASSERT_TRUE(m.ok()) << m.error().message;
  ASSERT_EQ(m->factors.size(), 2u);
  EXPECT_EQ(m->observed.size(), 6u);
  EXPECT_EQ(m->indicators[1][0], 3);
}

TEST(StatsCfaSyntax, RefusesWhatItDoesNotSupport) {
  EXPECT_EQ(parse_cfa_syntax("a =~ x1 + x2\nx1 ~~ x2").error().code, ErrorCode::kUnsupported);
  EXPECT_EQ(parse_cfa_syntax("a =~ 1*x1 + x2").error().code, ErrorCode::kUnsupported);
  EXPECT_EQ(parse_cfa_syntax("a =~ x1 + x2; b =~ a + x3").error().code, ErrorCode::kUnsupported);
  EXPECT_EQ(parse_cfa_syntax("a =~ x1 + ").error().code, ErrorCode::kParse);
  EXPECT_EQ(parse_cfa_syntax("   ").error().code, ErrorCode::kParse);
  EXPECT_EQ(parse_cfa_syntax("a =~ x1 + x1").error().code, ErrorCode::kParse);
}

TEST(StatsCfa, ReportsNotIdentifiedAndSingular) {
  const auto t = testing::read_table("hs.csv");
  auto two = parse_cfa_syntax("f =~ x1 + x2");        // 5 parameters, 3 moments
  ASSERT_TRUE(two.ok());
  auto r = fit_cfa(*two, model_data(t, *two));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("not identified"), std::string::npos) << r.error().message;

  auto m = parse_cfa_syntax("f =~ x1 + x2 + x3");
  ASSERT_TRUE(m.ok());
  Eigen::MatrixXd d = model_data(t, *m);
  d.col(2) = d.col(0) + d.col(1);                     // exactly collinear
  r = fit_cfa(*m, d);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("singular"), std::string::npos) << r.error().message;
  r = fit_cfa(*m, model_data(t, *m).topRows(3));      // fewer rows than variables + 1
  ASSERT_FALSE(r.ok());
}

TEST(StatsCfa, FlagsHeywoodCase) {
  // Three indicators where x3 is nearly x1: the just-identified solution has a negative residual.
  const auto t = testing::read_table("hs.csv");
  auto m = parse_cfa_syntax("f =~ x1 + x2 + x3");
  ASSERT_TRUE(m.ok());
  Eigen::MatrixXd d = model_data(t, *m);
  d.col(1) = 0.2 * d.col(0) + d.col(1);
  d.col(2) = 2.0 * d.col(0) + 0.05 * d.col(2);
  auto r = fit_cfa(*m, d);
  ASSERT_TRUE(r.ok()) << r.error().message;
  bool any_negative = (r->theta.array() < 0.0).any();
  EXPECT_EQ(r->heywood, any_negative);
  if (any_negative) { EXPECT_FALSE(r->warnings.empty()); }
}

TEST(StatsCfa, Deterministic) {
  const auto t = testing::read_table("hs.csv");
  auto m = parse_cfa_syntax("visual =~ x1 + x2 + x3; textual =~ x4 + x5 + x6; speed =~ x7 + x8 + x9");
  ASSERT_TRUE(m.ok());
  auto a = fit_cfa(*m, model_data(t, *m));
  auto b = fit_cfa(*m, model_data(t, *m));
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->chi2, b->chi2);
  EXPECT_EQ(a->lambda, b->lambda);
}

}  // namespace
}  // namespace fm::stats
