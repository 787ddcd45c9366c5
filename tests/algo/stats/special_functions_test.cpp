#include "algo/stats/special_functions.h"

#include <cstdio>

#include <gtest/gtest.h>

#include "tests/algo/stats/reference_data.h"

namespace fm::stats {
namespace {

using testing::near_rel;
using testing::rv;

TEST(StatsSpecialFunctions, MatchR) {
  EXPECT_TRUE(near_rel("qf", f_quantile(0.975, 1, 29), rv("fn/qf/0.975/1/29"), 1e-10));
  EXPECT_TRUE(near_rel("qf", f_quantile(0.975, 29, 1), rv("fn/qf/0.975/29/1"), 1e-10));
  EXPECT_TRUE(near_rel("qf", f_quantile(0.975, 29, 3.7), rv("fn/qf/0.975/29/3.7"), 1e-10));
  EXPECT_TRUE(near_rel("qf", f_quantile(0.975, 12.5, 29), rv("fn/qf/0.975/12.5/29"), 1e-10));
  EXPECT_TRUE(near_rel("pt", t_cdf(-2.5, 7), rv("fn/pt/-2.5/7"), 1e-12));
  EXPECT_TRUE(near_rel("pt", t_cdf(-12, 3), rv("fn/pt/-12/3"), 1e-12));
  EXPECT_TRUE(near_rel("pt", t_cdf(0.1, 300), rv("fn/pt/0.1/300"), 1e-12));
  EXPECT_TRUE(near_rel("pchisq", chisq_sf(85.306, 24), rv("fn/pchisq/85.306/24/upper"), 1e-11));
  EXPECT_TRUE(near_rel("pchisq", chisq_sf(3000, 2000), rv("fn/pchisq/3000/2000/upper"), 1e-9));
  EXPECT_TRUE(near_rel("pchisq_nc", noncentral_chisq_cdf(85.306, 24, 30), rv("fn/pchisq_nc/85.306/24/30"), 1e-10));
  EXPECT_TRUE(near_rel("pchisq_nc", noncentral_chisq_cdf(85.306, 24, 90), rv("fn/pchisq_nc/85.306/24/90"), 1e-10));
  EXPECT_TRUE(near_rel("pf", f_sf(4.2, 5, 40), rv("fn/pf/4.2/5/40/upper"), 1e-11));
  EXPECT_TRUE(near_rel("qnorm", normal_quantile(1e-10), rv("fn/qnorm/1e-10"), 1e-14));
  EXPECT_TRUE(near_rel("qnorm", normal_quantile(0.975), rv("fn/qnorm/0.975"), 1e-14));
  EXPECT_TRUE(near_rel("pnorm", normal_cdf(-9), rv("fn/pnorm/-9"), 1e-13));
}

TEST(StatsSpecialFunctions, UnirootFindsRoot) {
  const double r = r_uniroot([](double x) { return x * x - 2.0; }, 0.0, 2.0, 1e-12);
  EXPECT_NEAR(r, std::sqrt(2.0), 1e-11);
}

// Prints the worst relative error per quantity over the whole suite (for the report).
class WorstErrorPrinter : public ::testing::Environment {
 public:
  void TearDown() override {
    for (const auto& [k, v] : testing::worst()) std::printf("worst rel err %-16s %.3g\n", k.c_str(), v);
  }
};
const auto* const kPrinter = ::testing::AddGlobalTestEnvironment(new WorstErrorPrinter);

}  // namespace
}  // namespace fm::stats
