#include "tools/study_report.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace fm::tools {
namespace {

using nlohmann::ordered_json;

std::string fmt(const ordered_json& v, const char* spec = "%.4g") {
  if (!v.is_number()) return "-";
  char buf[64];
  std::snprintf(buf, sizeof buf, spec, v.get<double>());
  return buf;
}

std::string esc(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '<') o += "&lt;"; else if (c == '>') o += "&gt;"; else if (c == '&') o += "&amp;"; else o += c;
  }
  return o;
}

std::string scatter_svg(const std::vector<double>& x, const std::vector<double>& y, const std::string& xl,
                        const std::string& yl) {
  constexpr double kW = 260, kH = 200, kM = 36;
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  for (std::size_t i = 0; i < x.size(); ++i) {
    x0 = std::min(x0, x[i]); x1 = std::max(x1, x[i]); y0 = std::min(y0, y[i]); y1 = std::max(y1, y[i]);
  }
  if (!(x1 > x0)) x1 = x0 + 1;
  if (!(y1 > y0)) y1 = y0 + 1;
  auto px = [&](double v) { return kM + (v - x0) / (x1 - x0) * (kW - kM - 8); };
  auto py = [&](double v) { return kH - kM - (v - y0) / (y1 - y0) * (kH - kM - 8); };
  std::ostringstream s;
  s << "<svg xmlns='http://www.w3.org/2000/svg' width='" << kW << "' height='" << kH << "'>"
    << "<rect x='" << kM << "' y='8' width='" << kW - kM - 8 << "' height='" << kH - kM - 8
    << "' fill='none' stroke='#999'/>";
  for (std::size_t i = 0; i < x.size(); ++i)
    s << "<circle cx='" << px(x[i]) << "' cy='" << py(y[i]) << "' r='2.5' fill='#1f77b4'/>";
  const double n = static_cast<double>(x.size());
  double mx = 0, my = 0;
  for (std::size_t i = 0; i < x.size(); ++i) { mx += x[i] / n; my += y[i] / n; }
  double sxy = 0, sxx = 0;
  for (std::size_t i = 0; i < x.size(); ++i) { sxy += (x[i] - mx) * (y[i] - my); sxx += (x[i] - mx) * (x[i] - mx); }
  if (sxx > 0) {
    const double b = sxy / sxx, a = my - b * mx;
    s << "<line x1='" << px(x0) << "' y1='" << py(a + b * x0) << "' x2='" << px(x1) << "' y2='" << py(a + b * x1)
      << "' stroke='#d62728' stroke-width='1.5'/>";
  }
  s << "<text x='" << kW / 2 << "' y='" << kH - 6 << "' font-size='11' text-anchor='middle'>" << esc(xl) << "</text>"
    << "<text x='10' y='" << kH / 2 << "' font-size='11' text-anchor='middle' transform='rotate(-90 10 " << kH / 2
    << ")'>" << esc(yl) << "</text></svg>";
  return s.str();
}

std::string path_svg(const ordered_json& sem, const fm::stats::CfaModel& m) {
  std::size_t p = m.observed.size();
  const double kW = std::max(320.0, 90.0 * static_cast<double>(p)), kH = 300;
  std::ostringstream s;
  s << "<svg xmlns='http://www.w3.org/2000/svg' width='" << kW << "' height='" << kH << "'>";
  auto ox = [&](std::size_t i) { return (static_cast<double>(i) + 0.5) * kW / static_cast<double>(p); };
  auto fx = [&](std::size_t j) { return (static_cast<double>(j) + 0.5) * kW / static_cast<double>(m.factors.size()); };
  for (std::size_t j = 0; j < m.factors.size(); ++j)
    for (int i : m.indicators[j]) {
      const auto ii = static_cast<std::size_t>(i);
      const auto& e = sem["loadings"][m.factors[j]][m.observed[ii]];
      s << "<line x1='" << fx(j) << "' y1='90' x2='" << ox(ii) << "' y2='200' stroke='#333' marker-end='url(#a)'/>"
        << "<text x='" << (fx(j) + ox(ii)) / 2 + 4 << "' y='150' font-size='11'>" << fmt(e["std_all"], "%.2f") << "</text>";
    }
  s << "<defs><marker id='a' viewBox='0 0 10 10' refX='10' refY='5' markerWidth='6' markerHeight='6' orient='auto'>"
       "<path d='M0,0L10,5L0,10z'/></marker></defs>";
  for (std::size_t j = 0; j < m.factors.size(); ++j)
    s << "<ellipse cx='" << fx(j) << "' cy='65' rx='55' ry='25' fill='#eef' stroke='#333'/><text x='" << fx(j)
      << "' y='69' font-size='12' text-anchor='middle'>" << esc(m.factors[j]) << "</text>";
  for (std::size_t i = 0; i < p; ++i) {
    const auto& r = sem["residual_variances"][m.observed[i]];
    s << "<rect x='" << ox(i) - 38 << "' y='200' width='76' height='30' fill='#fff' stroke='#333'/><text x='" << ox(i)
      << "' y='219' font-size='11' text-anchor='middle'>" << esc(m.observed[i]) << "</text><text x='" << ox(i)
      << "' y='250' font-size='10' text-anchor='middle'>e " << fmt(r["std_all"], "%.2f") << "</text>";
  }
  s << "</svg>";
  return s.str();
}

}  // namespace

std::string study_to_text(const ordered_json& j) {
  std::ostringstream s;
  s << "rows: " << j["n"].get<long>() << "\n\nDescriptives and normality\n";
  char line[512];
  std::snprintf(line, sizeof line, "%-14s %4s %10s %10s %10s %10s %7s %9s %9s %9s %7s %9s\n", "variable", "n", "mean",
                "sd", "min", "max", "KS D", "p exact", "p asympt", "p Lillie", "SW W", "SW p");
  s << line;
  for (auto it = j["descriptives"].begin(); it != j["descriptives"].end(); ++it) {
    const auto& d = it.value();
    const auto& nm = j["normality"][it.key()];
    std::snprintf(line, sizeof line, "%-14s %4d %10s %10s %10s %10s %7s %9s %9s %9s %7s %9s\n", it.key().c_str(),
                  d["n"].get<int>(), fmt(d["mean"]).c_str(), fmt(d["sd"]).c_str(), fmt(d["min"]).c_str(),
                  fmt(d["max"]).c_str(), fmt(nm.value("ks_d", ordered_json()), "%.4f").c_str(),
                  fmt(nm.value("ks_p_exact", ordered_json())).c_str(), fmt(nm.value("ks_p_asymptotic", ordered_json())).c_str(),
                  fmt(nm.value("lilliefors_p", ordered_json())).c_str(), fmt(nm.value("sw_w", ordered_json()), "%.4f").c_str(),
                  fmt(nm.value("sw_p", ordered_json())).c_str());
    s << line;
  }
  s << "\nCorrelations (Pearson r [95% CI] p; Spearman rho p)\n";
  for (auto f = j["pearson"].begin(); f != j["pearson"].end(); ++f)
    for (auto o = f.value().begin(); o != f.value().end(); ++o) {
      const auto& c = o.value();
      const auto& r = j["spearman"][f.key()][o.key()];
      std::snprintf(line, sizeof line, "%-12s ~ %-10s n=%-4s r=%7s [%7s, %7s] p=%-9s rho=%7s p=%s\n", f.key().c_str(),
                    o.key().c_str(), fmt(c.value("n", ordered_json()), "%.0f").c_str(), fmt(c.value("r", ordered_json()), "%.3f").c_str(),
                    fmt(c.value("ci_low", ordered_json()), "%.3f").c_str(), fmt(c.value("ci_high", ordered_json()), "%.3f").c_str(),
                    fmt(c.value("p", ordered_json())).c_str(), fmt(r.value("rho", ordered_json()), "%.3f").c_str(),
                    fmt(r.value("p", ordered_json())).c_str());
      s << line;
    }
  for (const auto& ic : j["icc"]) {
    s << "\nICC " << ic["a"].get<std::string>() << " : " << ic["b"].get<std::string>() << " (n=" << ic["n"] << ")\n";
    if (ic.contains("error")) { s << "  " << ic["error"].get<std::string>() << "\n"; continue; }
    for (const char* k : {"icc1", "icc2", "icc3", "icc1k", "icc2k", "icc3k"}) {
      const auto& f = ic[k];
      std::snprintf(line, sizeof line, "  %-6s %7s  F(%s, %s) = %-8s p=%-9s [%7s, %7s]\n", k, fmt(f["value"], "%.4f").c_str(),
                    fmt(f["df1"], "%.4g").c_str(), fmt(f["df2"], "%.4g").c_str(), fmt(f["f"]).c_str(), fmt(f["p"]).c_str(),
                    fmt(f["lower"], "%.4f").c_str(), fmt(f["upper"], "%.4f").c_str());
      s << line;
    }
  }
  if (!j["sem"].is_null()) {
    const auto& m = j["sem"];
    std::snprintf(line, sizeof line, "\nCFA (ML, n=%d): chi2=%.3f df=%d p=%s CFI=%.3f TLI=%.3f RMSEA=%.3f [%.3f, %.3f] SRMR=%.3f\n",
                  m["n"].get<int>(), m["chi2"].get<double>(), m["df"].get<int>(), fmt(m["p"]).c_str(), m["cfi"].get<double>(),
                  m["tli"].get<double>(), m["rmsea"].get<double>(), m["rmsea_ci_low"].get<double>(),
                  m["rmsea_ci_high"].get<double>(), m["srmr"].get<double>());
    s << line;
    for (auto f = m["loadings"].begin(); f != m["loadings"].end(); ++f)
      for (auto i = f.value().begin(); i != f.value().end(); ++i) {
        const auto& e = i.value();
        std::snprintf(line, sizeof line, "  %-10s =~ %-10s est=%8s se=%8s z=%8s p=%-9s std.all=%s\n", f.key().c_str(),
                      i.key().c_str(), fmt(e["est"]).c_str(), fmt(e["se"]).c_str(), fmt(e["z"]).c_str(),
                      fmt(e["p"]).c_str(), fmt(e["std_all"], "%.3f").c_str());
        s << line;
      }
    for (auto f = m["factor_score_correlations"].begin(); f != m["factor_score_correlations"].end(); ++f)
      for (auto o = f.value().begin(); o != f.value().end(); ++o) {
        std::snprintf(line, sizeof line, "  score %-10s ~ %-10s r=%7s p=%s\n", f.key().c_str(), o.key().c_str(),
                      fmt(o.value().value("r", ordered_json()), "%.3f").c_str(), fmt(o.value().value("p", ordered_json())).c_str());
        s << line;
      }
  }
  for (const auto& n : j["notes"]) s << "note: " << n.get<std::string>() << "\n";
  return s.str();
}

Status write_study_report(const std::string& dir, const ordered_json& j, const CsvTable& table,
                          const std::vector<std::string>& features, const std::vector<std::string>& outcomes,
                          const fm::stats::CfaModel* model) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return make_error(ErrorCode::kIo, "report: cannot create " + dir + ": " + ec.message());
  std::ostringstream h;
  h << "<!DOCTYPE html><html><head><meta charset='utf-8'><title>facemorph study</title><style>"
       "body{font-family:sans-serif;margin:2em}table{border-collapse:collapse;margin:1em 0}"
       "td,th{border:1px solid #bbb;padding:3px 8px;text-align:right}th{background:#eee}"
       ".plots svg{margin:4px;border:1px solid #eee}</style></head><body>"
    << "<h1>facemorph study</h1><p>" << esc(table.path) << ": " << j["n"] << " rows</p>";
  h << "<h2>Table 2. Descriptives and normality</h2><table><tr><th>variable</th><th>n</th><th>mean</th><th>sd</th>"
       "<th>min</th><th>max</th><th>KS D</th><th>p exact</th><th>p asymptotic</th><th>p Lilliefors</th><th>SW W</th><th>SW p</th></tr>";
  for (auto it = j["descriptives"].begin(); it != j["descriptives"].end(); ++it) {
    const auto& d = it.value();
    const auto& n = j["normality"][it.key()];
    h << "<tr><th>" << esc(it.key()) << "</th><td>" << d["n"] << "</td><td>" << fmt(d["mean"]) << "</td><td>" << fmt(d["sd"])
      << "</td><td>" << fmt(d["min"]) << "</td><td>" << fmt(d["max"]) << "</td><td>" << fmt(n.value("ks_d", ordered_json()))
      << "</td><td>" << fmt(n.value("ks_p_exact", ordered_json())) << "</td><td>" << fmt(n.value("ks_p_asymptotic", ordered_json()))
      << "</td><td>" << fmt(n.value("lilliefors_p", ordered_json())) << "</td><td>" << fmt(n.value("sw_w", ordered_json()))
      << "</td><td>" << fmt(n.value("sw_p", ordered_json())) << "</td></tr>";
  }
  h << "</table><h2>Table 3. Pearson correlations (r, 95% CI, p) and Spearman rho</h2><table><tr><th></th>";
  for (const auto& o : outcomes) h << "<th>" << esc(o) << "</th>";
  h << "</tr>";
  for (const auto& f : features) {
    h << "<tr><th>" << esc(f) << "</th>";
    for (const auto& o : outcomes) {
      const auto& c = j["pearson"][f][o];
      const auto& r = j["spearman"][f][o];
      h << "<td>r=" << fmt(c.value("r", ordered_json()), "%.3f") << " [" << fmt(c.value("ci_low", ordered_json()), "%.2f") << ", "
        << fmt(c.value("ci_high", ordered_json()), "%.2f") << "]<br>p=" << fmt(c.value("p", ordered_json())) << "<br>&rho;="
        << fmt(r.value("rho", ordered_json()), "%.3f") << " p=" << fmt(r.value("p", ordered_json())) << "</td>";
    }
    h << "</tr>";
  }
  h << "</table>";
  if (!j["icc"].empty()) {
    h << "<h2>Table 4. Intraclass correlations</h2><table><tr><th>pair</th><th>form</th><th>ICC</th><th>F</th><th>df1</th>"
         "<th>df2</th><th>p</th><th>lower</th><th>upper</th></tr>";
    for (const auto& ic : j["icc"]) {
      if (ic.contains("error")) continue;
      for (const char* k : {"icc1", "icc2", "icc3", "icc1k", "icc2k", "icc3k"}) {
        const auto& f = ic[k];
        h << "<tr><th>" << esc(ic["a"].get<std::string>() + " : " + ic["b"].get<std::string>()) << "</th><td>" << k << "</td><td>"
          << fmt(f["value"]) << "</td><td>" << fmt(f["f"]) << "</td><td>" << fmt(f["df1"]) << "</td><td>" << fmt(f["df2"])
          << "</td><td>" << fmt(f["p"]) << "</td><td>" << fmt(f["lower"]) << "</td><td>" << fmt(f["upper"]) << "</td></tr>";
      }
    }
    h << "</table>";
  }
  if (model && !j["sem"].is_null()) {
    const auto& m = j["sem"];
    h << "<h2>Table 5. Confirmatory factor analysis (ML)</h2><p>n=" << m["n"] << ", &chi;&sup2;=" << fmt(m["chi2"], "%.3f")
      << ", df=" << m["df"] << ", p=" << fmt(m["p"]) << ", CFI=" << fmt(m["cfi"], "%.3f") << ", TLI=" << fmt(m["tli"], "%.3f")
      << ", RMSEA=" << fmt(m["rmsea"], "%.3f") << " [" << fmt(m["rmsea_ci_low"], "%.3f") << ", " << fmt(m["rmsea_ci_high"], "%.3f")
      << "], SRMR=" << fmt(m["srmr"], "%.3f") << "</p><table><tr><th>factor</th><th>indicator</th><th>est</th><th>se</th><th>z</th>"
         "<th>p</th><th>std.all</th></tr>";
    for (auto f = m["loadings"].begin(); f != m["loadings"].end(); ++f)
      for (auto i = f.value().begin(); i != f.value().end(); ++i)
        h << "<tr><th>" << esc(f.key()) << "</th><th>" << esc(i.key()) << "</th><td>" << fmt(i.value()["est"]) << "</td><td>"
          << fmt(i.value()["se"]) << "</td><td>" << fmt(i.value()["z"]) << "</td><td>" << fmt(i.value()["p"]) << "</td><td>"
          << fmt(i.value()["std_all"], "%.3f") << "</td></tr>";
    h << "</table><h3>Path diagram (standardised)</h3>" << path_svg(m, *model);
    for (const auto& w : m["warnings"]) h << "<p><b>warning:</b> " << esc(w.get<std::string>()) << "</p>";
  }
  h << "<h2>Measurements against outcomes</h2><div class='plots'>";
  for (const auto& f : features)
    for (const auto& o : outcomes) {
      auto xf = table.numeric_column(f);
      auto yo = table.numeric_column(o);
      if (!xf || !yo) continue;
      std::vector<double> x, y;
      for (Eigen::Index r = 0; r < xf->size(); ++r)
        if (!std::isnan((*xf)[r]) && !std::isnan((*yo)[r])) { x.push_back((*xf)[r]); y.push_back((*yo)[r]); }
      h << scatter_svg(x, y, f, o);
    }
  h << "</div>";
  for (const auto& n : j["notes"]) h << "<p>note: " << esc(n.get<std::string>()) << "</p>";
  h << "</body></html>\n";
  const std::string path = dir + "/index.html";
  std::ofstream out(path, std::ios::binary);
  out << h.str();
  if (!out) return make_error(ErrorCode::kIo, "report: cannot write " + path);
  return {};
}

}  // namespace fm::tools
