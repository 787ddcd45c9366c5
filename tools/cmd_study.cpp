// facemorph study --csv FILE [--model "f =~ a + b + c"] [--features a,b] [--outcomes x,y]
//                 [--icc a:b]... [--json] [--report DIR]
// The statistics of the paper's section 5 (DESIGN.md "Statistics") on a table of measurements.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "algo/stats/cfa_fit.h"
#include "algo/stats/cfa_syntax.h"
#include "algo/stats/correlation.h"
#include "algo/stats/descriptives.h"
#include "algo/stats/icc.h"
#include "algo/stats/ks_test.h"
#include "algo/stats/shapiro_wilk.h"
#include "tools/commands.h"
#include "tools/csv_table.h"
#include "tools/study_report.h"

namespace fm::tools {
namespace study_command {  // this command's own names (fm_tools_lib is a unity build)
namespace {

using nlohmann::ordered_json;
using namespace fm::stats;

struct StudyOptions {
  std::string csv_path, model, report_dir;
  std::vector<std::string> features, outcomes, icc_pairs;
  bool json = false;
};

int fail(const std::string& what, int status) {
  std::fprintf(stderr, "facemorph study: %s\n", what.c_str());
  return status;
}

// Rows where every given column is present.
std::vector<Eigen::Index> complete_rows(const std::vector<const Eigen::VectorXd*>& cols) {
  std::vector<Eigen::Index> rows;
  const Eigen::Index n = cols.empty() ? 0 : cols.front()->size();
  for (Eigen::Index r = 0; r < n; ++r) {
    bool ok = true;
    for (const auto* c : cols) ok = ok && !std::isnan((*c)[r]);
    if (ok) rows.push_back(r);
  }
  return rows;
}

Eigen::VectorXd take(const Eigen::VectorXd& v, const std::vector<Eigen::Index>& rows) {
  Eigen::VectorXd out(static_cast<Eigen::Index>(rows.size()));
  for (std::size_t i = 0; i < rows.size(); ++i) out[static_cast<Eigen::Index>(i)] = v[rows[i]];
  return out;
}

ordered_json num(double x) { return std::isfinite(x) ? ordered_json(x) : ordered_json(nullptr); }

ordered_json estimate_json(const CfaEstimate& e) {
  return {{"est", num(e.est)}, {"se", num(e.se)}, {"z", num(e.z)}, {"p", num(e.p)}, {"std_all", num(e.std_all)}};
}

struct Study {
  ordered_json out;
  std::vector<std::string> notes;  // one line each; also printed in text mode
};

Result<Eigen::VectorXd> column(const CsvTable& t, const std::string& name) { return t.numeric_column(name); }

constexpr const char* kDefaultModel = "face =~ morpho_e + morpho_g + annuli + ab";

int run_study(const StudyOptions& o) {
  auto table = read_csv_table(o.csv_path);
  if (!table) return fail(table.error().message, kExitBadInput);
  const CsvTable& t = *table;

  std::optional<CfaModel> model;
  std::string model_text = o.model;
  // The paper's single-factor "Face Morphology" model is the default when its four columns exist.
  if (model_text.empty() && t.column_index("morpho_e") >= 0 && t.column_index("morpho_g") >= 0 &&
      t.column_index("annuli") >= 0 && t.column_index("ab") >= 0) {
    model_text = kDefaultModel;
  }
  if (!model_text.empty()) {
    auto m = parse_cfa_syntax(model_text);
    if (!m) return fail(m.error().message, kExitBadInput);
    model = std::move(*m);
  }
  std::vector<std::string> outcomes = o.outcomes;
  if (outcomes.empty()) {
    for (const char* c : {"weight", "bmi", "waist", "hip", "neck", "fat_mass"})
      if (t.column_index(c) >= 0) outcomes.emplace_back(c);
  }
  std::vector<std::string> features = o.features;
  if (features.empty()) {
    if (model) features = model->observed;
    else
      for (const auto& h : t.header)
        if (std::find(outcomes.begin(), outcomes.end(), h) == outcomes.end()) features.push_back(h);
  }
  std::vector<std::pair<std::string, std::string>> pairs;
  for (const auto& p : o.icc_pairs) {
    const auto colon = p.find(':');
    if (colon == std::string::npos || colon == 0 || colon + 1 == p.size()) {
      return fail("--icc expects COLUMN_A:COLUMN_B, got \"" + p + "\"", kExitBadInput);
    }
    pairs.emplace_back(p.substr(0, colon), p.substr(colon + 1));
  }
  // Every named column must exist and be numeric.
  std::vector<std::string> used = features;
  for (const auto& c : outcomes) used.push_back(c);
  if (model) for (const auto& c : model->observed) used.push_back(c);
  for (const auto& [a, b] : pairs) { used.push_back(a); used.push_back(b); }
  std::map<std::string, Eigen::VectorXd> cols;
  for (const auto& c : used) {
    if (cols.count(c)) continue;
    if (t.column_index(c) < 0) {
      return fail("csv " + t.path + ": no column \"" + c + "\"" + (model && std::find(model->observed.begin(), model->observed.end(), c) != model->observed.end() ? " (named in the model)" : ""), kExitBadInput);
    }
    auto v = column(t, c);
    if (!v) return fail(v.error().message, kExitBadInput);
    cols.emplace(c, std::move(*v));
  }
  if (t.rows.empty()) return fail("csv " + t.path + ": no data rows", kExitBadInput);

  Study s;
  ordered_json& j = s.out;
  const auto n_rows = static_cast<Eigen::Index>(t.rows.size());
  j["n"] = n_rows;
  // Descriptives and normality for every feature and outcome.
  std::vector<std::string> univariate = features;
  for (const auto& c : outcomes)
    if (std::find(univariate.begin(), univariate.end(), c) == univariate.end()) univariate.push_back(c);
  j["descriptives"] = ordered_json::object();
  j["normality"] = ordered_json::object();
  for (const auto& c : univariate) {
    const auto rows = complete_rows({&cols[c]});
    const Eigen::VectorXd x = take(cols[c], rows);
    const Descriptives d = describe(x);
    j["descriptives"][c] = {{"n", d.n}, {"missing", n_rows - d.n}, {"mean", num(d.mean)}, {"sd", num(d.sd)},
                            {"min", num(d.min)}, {"max", num(d.max)}};
    ordered_json nj = ordered_json::object();
    auto ks = ks_normal(x);
    if (ks) {
      nj["ks_d"] = num(ks->d); nj["ks_p_exact"] = num(ks->p_exact); nj["ks_p_asymptotic"] = num(ks->p_asymptotic);
      nj["lilliefors_p"] = num(ks->p_lilliefors); nj["ties"] = ks->ties;
    } else {
      nj["error"] = ks.error().message;
    }
    auto sw = shapiro_wilk(x);
    if (sw) { nj["sw_w"] = num(sw->w); nj["sw_p"] = num(sw->p); }
    else nj["sw_error"] = sw.error().message;
    j["normality"][c] = nj;
    if (d.n < n_rows) s.notes.push_back(c + ": " + std::to_string(n_rows - d.n) + " missing value(s) dropped");
  }
  // Correlations, pairwise complete.
  j["pearson"] = ordered_json::object();
  j["spearman"] = ordered_json::object();
  for (const auto& f : features) {
    j["pearson"][f] = ordered_json::object();
    j["spearman"][f] = ordered_json::object();
    for (const auto& oc : outcomes) {
      const auto rows = complete_rows({&cols[f], &cols[oc]});
      const Eigen::VectorXd x = take(cols[f], rows), y = take(cols[oc], rows);
      auto c = pearson(x, y);
      auto r = spearman(x, y);
      const auto dropped = n_rows - static_cast<Eigen::Index>(rows.size());
      if (c) j["pearson"][f][oc] = {{"n", c->n}, {"dropped", dropped}, {"r", num(c->r)}, {"p", num(c->p)},
                                    {"ci_low", num(c->ci_low)}, {"ci_high", num(c->ci_high)}};
      else j["pearson"][f][oc] = {{"n", rows.size()}, {"error", c.error().message}};
      if (r) j["spearman"][f][oc] = {{"n", r->n}, {"rho", num(r->rho)}, {"p", num(r->p)}, {"ties", r->ties}};
      else j["spearman"][f][oc] = {{"n", rows.size()}, {"error", r.error().message}};
    }
  }
  if (!features.empty() && !outcomes.empty()) {
    s.notes.push_back("Spearman p-values use the t approximation on n-2 df (R cor.test with exact = FALSE; "
                      "R's default without ties uses the AS 89 series)");
  }
  // ICC.
  j["icc"] = ordered_json::array();
  for (const auto& [a, b] : pairs) {
    const auto rows = complete_rows({&cols[a], &cols[b]});
    Eigen::MatrixXd m(static_cast<Eigen::Index>(rows.size()), 2);
    m << take(cols[a], rows), take(cols[b], rows);
    ordered_json ij = {{"a", a}, {"b", b}, {"n", rows.size()}, {"dropped", n_rows - static_cast<Eigen::Index>(rows.size())}};
    auto r = icc(m);
    if (r) {
      static constexpr const char* kKeys[6] = {"icc1", "icc2", "icc3", "icc1k", "icc2k", "icc3k"};
      for (std::size_t i = 0; i < 6; ++i) {
        const IccForm& fo = r->forms[i];
        ij[kKeys[i]] = {{"value", num(fo.value)}, {"f", num(fo.f)}, {"df1", num(fo.df1)}, {"df2", num(fo.df2)},
                        {"p", num(fo.p)}, {"lower", num(fo.lower)}, {"upper", num(fo.upper)}};
      }
    } else {
      ij["error"] = r.error().message;
    }
    j["icc"].push_back(ij);
  }
  // CFA.
  j["sem"] = nullptr;
  if (model) {
    std::vector<const Eigen::VectorXd*> mc;
    for (const auto& c : model->observed) mc.push_back(&cols[c]);
    const auto rows = complete_rows(mc);
    Eigen::MatrixXd data(static_cast<Eigen::Index>(rows.size()), static_cast<Eigen::Index>(mc.size()));
    for (std::size_t c = 0; c < mc.size(); ++c) data.col(static_cast<Eigen::Index>(c)) = take(*mc[c], rows);
    auto fit = fit_cfa(*model, data);
    if (!fit) {
      const bool bad_input = fit.error().code == ErrorCode::kInvalidArgument;
      return fail(fit.error().message + (rows.size() < static_cast<std::size_t>(n_rows)
                                             ? " (" + std::to_string(n_rows - static_cast<Eigen::Index>(rows.size())) + " incomplete rows dropped)"
                                             : ""),
                  bad_input ? kExitBadInput : kExitNotMeasurable);
    }
    const CfaFit& f = *fit;
    ordered_json sj = {{"n", f.n}, {"dropped", n_rows - f.n}, {"chi2", f.chi2}, {"df", f.df}, {"p", num(f.p_value)},
                       {"cfi", f.cfi}, {"tli", f.tli}, {"rmsea", f.rmsea}, {"rmsea_ci_low", f.rmsea_ci_low},
                       {"rmsea_ci_high", f.rmsea_ci_high}, {"srmr", f.srmr}, {"baseline_chi2", f.baseline_chi2},
                       {"baseline_df", f.baseline_df}, {"iterations", f.iterations}};
    sj["loadings"] = ordered_json::object();
    for (std::size_t fi = 0; fi < model->factors.size(); ++fi) {
      ordered_json lj = ordered_json::object();
      for (std::size_t k = 0; k < model->indicators[fi].size(); ++k)
        lj[model->observed[static_cast<std::size_t>(model->indicators[fi][k])]] = estimate_json(f.loadings[fi][k]);
      sj["loadings"][model->factors[fi]] = lj;
    }
    sj["residual_variances"] = ordered_json::object();
    for (std::size_t i = 0; i < model->observed.size(); ++i) {
      const auto& e = f.residual_variances[i];
      sj["residual_variances"][model->observed[i]] = {{"est", num(e.est)}, {"se", num(e.se)}, {"std_all", num(e.std_all)}};
    }
    sj["factor_variances"] = ordered_json::object();
    sj["factor_covariances"] = ordered_json::array();
    for (std::size_t a = 0; a < model->factors.size(); ++a) {
      sj["factor_variances"][model->factors[a]] = estimate_json(f.factor_covariances[a][a]);
      for (std::size_t b = a + 1; b < model->factors.size(); ++b) {
        ordered_json cj = estimate_json(f.factor_covariances[a][b]);
        cj["a"] = model->factors[a];
        cj["b"] = model->factors[b];
        sj["factor_covariances"].push_back(cj);
      }
    }
    const Eigen::MatrixXd scores = cfa_factor_scores(f, data);
    sj["factor_scores"] = ordered_json::array();
    for (Eigen::Index r = 0; r < scores.rows(); ++r) {
      ordered_json rj = {{"row", rows[static_cast<std::size_t>(r)] + 1}};
      for (std::size_t fi = 0; fi < model->factors.size(); ++fi) rj[model->factors[fi]] = scores(r, static_cast<Eigen::Index>(fi));
      sj["factor_scores"].push_back(rj);
    }
    sj["factor_score_correlations"] = ordered_json::object();
    for (std::size_t fi = 0; fi < model->factors.size(); ++fi) {
      Eigen::VectorXd full = Eigen::VectorXd::Constant(n_rows, std::nan(""));
      for (std::size_t r = 0; r < rows.size(); ++r) full[rows[r]] = scores(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(fi));
      ordered_json fj = ordered_json::object();
      for (const auto& oc : outcomes) {
        const auto rr = complete_rows({&full, &cols[oc]});
        auto c = pearson(take(full, rr), take(cols[oc], rr));
        if (c) fj[oc] = {{"n", c->n}, {"r", num(c->r)}, {"p", num(c->p)}};
        else fj[oc] = {{"n", rr.size()}, {"error", c.error().message}};
      }
      sj["factor_score_correlations"][model->factors[fi]] = fj;
    }
    sj["warnings"] = f.warnings;
    for (const auto& w : f.warnings) s.notes.push_back("sem: " + w);
    if (f.n < n_rows) s.notes.push_back("sem: " + std::to_string(n_rows - f.n) + " incomplete row(s) dropped");
    j["sem"] = sj;
  }
  j["notes"] = s.notes;

  if (!o.report_dir.empty()) {
    auto st = write_study_report(o.report_dir, j, t, features, outcomes, model ? &*model : nullptr);
    if (!st) return fail(st.error().message, kExitBadInput);
  }
  if (o.json) {
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    std::printf("%s", study_to_text(j).c_str());
  }
  return kExitOk;
}

}  // namespace
}  // namespace study_command

void add_study_command(CLI::App& app, Runner& chosen) {
  using namespace study_command;
  auto o = std::make_shared<StudyOptions>();
  CLI::App* sub = app.add_subcommand("study", "statistics of a study table: normality, correlations, ICC, CFA");
  sub->add_option("--csv", o->csv_path, "table with a header row, comma separated; empty or NA = missing")->required();
  sub->add_option("--model", o->model,
                  "lavaan measurement model (default, when the CSV has the four columns: \"face =~ morpho_e + morpho_g + annuli + ab\")");
  sub->add_option("--features", o->features, "measurement columns (default: the model's, or all but the outcomes)")
      ->delimiter(',');
  sub->add_option("--outcomes", o->outcomes, "outcome columns (default: weight,bmi,waist,hip,neck,fat_mass if present)")
      ->delimiter(',');
  sub->add_option("--icc", o->icc_pairs, "A:B, two columns measuring the same thing (repeatable)");
  sub->add_flag("--json", o->json, "print one JSON object");
  sub->add_option("--report", o->report_dir, "write DIR/index.html (self-contained)");
  sub->callback([o, &chosen] { chosen = [o] { return run_study(*o); }; });
}

}  // namespace fm::tools
