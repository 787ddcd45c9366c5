# Reference values for tests/algo/stats (fm_test_stats), from R itself.
# Run from this folder:  Rscript make_reference.R
# Needs: r-base-core r-cran-lavaan r-cran-psych r-cran-nortest (Debian 12: R 4.2.2, lavaan 0.6-14,
# psych 2.2.9, nortest 1.0-4). Writes:
#   hs.csv         lavaan::HolzingerSwineford1939 x1..x9, ageyr, grade (grade has one NA)
#   face.csv       30 simulated subjects: 4 face measurements, 6 body outcomes, a second-scanner
#                  copy of the 4 measurements (suffix _2) for the ICC
#   reference.csv  key,value (value printed with 17 significant digits); keys are slash paths
suppressPackageStartupMessages({ library(lavaan); library(psych); library(nortest) })

out <- new.env(); out$keys <- character(0); out$vals <- numeric(0)
put <- function(key, value) {
  out$keys <- c(out$keys, key); out$vals <- c(out$vals, as.numeric(value))
}

## --- data --------------------------------------------------------------------------------------
hs <- HolzingerSwineford1939[, c(paste0("x", 1:9), "ageyr", "grade")]
hs[, 1:9] <- round(hs[, 1:9], 6)   # the published values are rational; keep the CSV exact
write.csv(hs, "hs.csv", row.names = FALSE, na = "NA")
hs <- read.csv("hs.csv")

set.seed(20160101)
n <- 30
face <- rnorm(n)
fat <- 0.8 * face + rnorm(n, sd = 0.6)
d <- data.frame(
  morpho_e = 1.9 + 0.06 * face + rnorm(n, sd = 0.03),
  morpho_g = 2.1 + 0.07 * face + rnorm(n, sd = 0.035),
  annuli   = 0.95 + 0.05 * face + rnorm(n, sd = 0.03),
  ab       = 2.4 + 0.08 * face + rnorm(n, sd = 0.05),
  weight   = 78 + 12 * fat + rnorm(n, sd = 5),
  bmi      = 26 + 3.5 * fat + rnorm(n, sd = 1.5),
  waist    = 90 + 9 * fat + rnorm(n, sd = 4),
  hip      = 102 + 6 * fat + rnorm(n, sd = 3.5),
  neck     = 38 + 2 * fat + rnorm(n, sd = 1.2),
  fat_mass = 24 + 7 * fat + rnorm(n, sd = 3))
for (m in c("morpho_e", "morpho_g", "annuli", "ab"))
  d[[paste0(m, "_2")]] <- d[[m]] + 0.004 + rnorm(n, sd = 0.012)
d <- round(d, 4)
write.csv(d, "face.csv", row.names = FALSE)
d <- read.csv("face.csv")

## --- descriptives and normality ------------------------------------------------------------------
univariate <- function(prefix, x) {
  x <- x[!is.na(x)]
  put(paste0(prefix, "/n"), length(x)); put(paste0(prefix, "/mean"), mean(x))
  put(paste0(prefix, "/sd"), sd(x)); put(paste0(prefix, "/min"), min(x)); put(paste0(prefix, "/max"), max(x))
  ke <- suppressWarnings(ks.test(x, "pnorm", mean(x), sd(x), exact = TRUE))
  ka <- suppressWarnings(ks.test(x, "pnorm", mean(x), sd(x), exact = FALSE))
  put(paste0(prefix, "/ks_d"), ke$statistic); put(paste0(prefix, "/ks_p_exact"), ke$p.value)
  put(paste0(prefix, "/ks_p_asymptotic"), ka$p.value)
  # ks.test sums the Kolmogorov series only to tol = 1e-6 (for sqrt(n) D < 1 that is one term);
  # the same C routine with a tiny tolerance gives the full series
  put(paste0(prefix, "/ks_p_asymptotic_full"),
      1 - .Call(stats:::C_pKS2, sqrt(length(x)) * ke$statistic, 1e-16))
  if (length(x) > 4) put(paste0(prefix, "/lillie_p"), lillie.test(x)$p.value)
  sw <- shapiro.test(x)
  put(paste0(prefix, "/sw_w"), sw$statistic); put(paste0(prefix, "/sw_p"), sw$p.value)
}
for (v in names(d)) univariate(paste0("face/", v), d[[v]])
for (v in paste0("x", 1:9)) univariate(paste0("hs/", v), hs[[v]])
# small samples exercise the n <= 11 branch of Royston and the n = 3 exact case
for (k in c(3, 4, 5, 7, 11, 12)) univariate(paste0("face_head", k, "/morpho_e"), head(d$morpho_e, k))

## --- correlations ----------------------------------------------------------------------------------
features <- c("morpho_e", "morpho_g", "annuli", "ab")
outcomes <- c("weight", "bmi", "waist", "hip", "neck", "fat_mass")
for (f in features) for (o in outcomes) {
  ct <- cor.test(d[[f]], d[[o]])
  k <- paste0("face/pearson/", f, "/", o)
  put(paste0(k, "/r"), ct$estimate); put(paste0(k, "/t"), ct$statistic); put(paste0(k, "/p"), ct$p.value)
  put(paste0(k, "/ci_low"), ct$conf.int[1]); put(paste0(k, "/ci_high"), ct$conf.int[2])
  st <- suppressWarnings(cor.test(d[[f]], d[[o]], method = "spearman", exact = FALSE))
  k <- paste0("face/spearman/", f, "/", o)
  put(paste0(k, "/rho"), st$estimate); put(paste0(k, "/p"), st$p.value)
  se <- suppressWarnings(cor.test(d[[f]], d[[o]], method = "spearman"))   # AS 89 (no ties, n < 1290)
  put(paste0(k, "/p_r_default"), se$p.value)
}
# with ties and a missing value (grade has one NA): R drops the incomplete pair
ct <- cor.test(hs$x1, hs$grade)
put("hs/pearson/x1/grade/r", ct$estimate); put("hs/pearson/x1/grade/p", ct$p.value)
put("hs/pearson/x1/grade/n", sum(complete.cases(hs$x1, hs$grade)))
st <- suppressWarnings(cor.test(hs$x1, hs$ageyr, method = "spearman", exact = FALSE))
put("hs/spearman/x1/ageyr/rho", st$estimate); put("hs/spearman/x1/ageyr/p", st$p.value)

## --- ICC ---------------------------------------------------------------------------------------------
for (f in features) {
  ic <- ICC(d[, c(f, paste0(f, "_2"))], lmer = FALSE)$results
  for (i in 1:6) {
    k <- paste0("face/icc/", f, "/", ic$type[i])
    put(paste0(k, "/value"), ic$ICC[i]); put(paste0(k, "/f"), ic$F[i]); put(paste0(k, "/df1"), ic$df1[i])
    put(paste0(k, "/df2"), ic$df2[i]); put(paste0(k, "/p"), ic$p[i])
    put(paste0(k, "/lower"), ic[["lower bound"]][i]); put(paste0(k, "/upper"), ic[["upper bound"]][i])
  }
}
# three raters (columns) as well
ic <- ICC(d[, c("morpho_e", "morpho_e_2", "morpho_g")], lmer = FALSE)$results
for (i in 1:6) {
  k <- paste0("face/icc3raters/", ic$type[i])
  put(paste0(k, "/value"), ic$ICC[i]); put(paste0(k, "/f"), ic$F[i]); put(paste0(k, "/p"), ic$p[i])
  put(paste0(k, "/lower"), ic[["lower bound"]][i]); put(paste0(k, "/upper"), ic[["upper bound"]][i])
}

## --- CFA -----------------------------------------------------------------------------------------------
cfa_reference <- function(prefix, model, data, outcomes) {
  fit <- cfa(model, data = data)
  fm <- fitMeasures(fit, c("chisq", "df", "pvalue", "cfi", "tli", "rmsea", "rmsea.ci.lower",
                           "rmsea.ci.upper", "srmr", "baseline.chisq", "baseline.df", "fmin"))
  for (nm in names(fm)) put(paste0(prefix, "/fit/", nm), fm[[nm]])
  put(paste0(prefix, "/fit/ntotal"), lavInspect(fit, "ntotal"))
  pe <- parameterEstimates(fit)
  ss <- standardizedSolution(fit)
  for (i in seq_len(nrow(pe))) {
    k <- paste0(prefix, "/par/", pe$lhs[i], pe$op[i], pe$rhs[i])
    put(paste0(k, "/est"), pe$est[i]); put(paste0(k, "/se"), pe$se[i])
    put(paste0(k, "/z"), pe$z[i]); put(paste0(k, "/p"), pe$pvalue[i])
    put(paste0(k, "/std_all"), ss$est.std[i])
  }
  fs <- lavPredict(fit, method = "regression")
  for (r in seq_len(nrow(fs))) for (f in colnames(fs))
    put(paste0(prefix, "/scores/", r, "/", f), fs[r, f])
  for (f in colnames(fs)) for (o in outcomes) {
    ct <- cor.test(fs[, f], data[[o]])
    put(paste0(prefix, "/score_cor/", f, "/", o, "/r"), ct$estimate)
    put(paste0(prefix, "/score_cor/", f, "/", o, "/p"), ct$p.value)
  }
}
cfa_reference("hs/cfa", "visual =~ x1 + x2 + x3; textual =~ x4 + x5 + x6; speed =~ x7 + x8 + x9",
              hs, c("ageyr", "grade"))
cfa_reference("face/cfa", "face =~ morpho_e + morpho_g + annuli + ab", d, outcomes)

## --- special functions at awkward arguments -------------------------------------------------------------
put("fn/qf/0.975/1/29", qf(0.975, 1, 29)); put("fn/qf/0.975/29/1", qf(0.975, 29, 1))
put("fn/qf/0.975/29/3.7", qf(0.975, 29, 3.7)); put("fn/qf/0.975/12.5/29", qf(0.975, 12.5, 29))
put("fn/pt/-2.5/7", pt(-2.5, 7)); put("fn/pt/-12/3", pt(-12, 3)); put("fn/pt/0.1/300", pt(0.1, 300))
put("fn/pchisq/85.306/24/upper", pchisq(85.306, 24, lower.tail = FALSE))
put("fn/pchisq/3000/2000/upper", pchisq(3000, 2000, lower.tail = FALSE))
put("fn/pchisq_nc/85.306/24/30", pchisq(85.306, 24, ncp = 30))
put("fn/pchisq_nc/85.306/24/90", pchisq(85.306, 24, ncp = 90))
put("fn/pf/4.2/5/40/upper", pf(4.2, 5, 40, lower.tail = FALSE))
put("fn/qnorm/1e-10", qnorm(1e-10)); put("fn/qnorm/0.975", qnorm(0.975)); put("fn/pnorm/-9", pnorm(-9))

writeLines(paste0(out$keys, ",", sprintf("%.17g", out$vals)), "reference.csv")
cat("wrote", length(out$keys), "values\n")
