// Test helper: the R reference values and datasets in reference/ (made by make_reference.R).
#pragma once

#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <gtest/gtest.h>

#ifndef FM_STATS_REF_DIR
#error "FM_STATS_REF_DIR must point at tests/algo/stats/reference"
#endif

namespace fm::stats::testing {

inline const std::map<std::string, double>& reference() {
  static const std::map<std::string, double> ref = [] {
    std::map<std::string, double> m;
    std::ifstream in(std::string(FM_STATS_REF_DIR) + "/reference.csv");
    std::string line;
    while (std::getline(in, line)) {
      const auto comma = line.rfind(',');
      const std::string v = line.substr(comma + 1);
      m[line.substr(0, comma)] = v == "NA" ? std::nan("") : std::stod(v);
    }
    return m;
  }();
  return ref;
}

inline double rv(const std::string& key) {
  const auto it = reference().find(key);
  if (it == reference().end()) {
    ADD_FAILURE() << "no reference value " << key;
    return std::nan("");
  }
  return it->second;
}

struct Table {
  std::vector<std::string> names;
  std::vector<std::vector<double>> rows;  // NaN for NA
  Eigen::VectorXd column(const std::string& name) const {
    std::size_t c = 0;
    while (c < names.size() && names[c] != name) ++c;
    Eigen::VectorXd v(static_cast<Eigen::Index>(rows.size()));
    for (std::size_t r = 0; r < rows.size(); ++r) v[static_cast<Eigen::Index>(r)] = rows[r].at(c);
    return v;
  }
};

inline Table read_table(const std::string& file) {
  Table t;
  std::ifstream in(std::string(FM_STATS_REF_DIR) + "/" + file);
  std::string line;
  bool header = true;
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::string cell;
    std::vector<double> row;
    while (std::getline(ss, cell, ',')) {
      if (!cell.empty() && cell.front() == '"') cell = cell.substr(1, cell.size() - 2);
      if (header) t.names.push_back(cell);
      else row.push_back(cell == "NA" ? std::nan("") : std::stod(cell));
    }
    if (!header) t.rows.push_back(row);
    header = false;
  }
  return t;
}

// Worst relative error seen per quantity, printed at exit so the report can quote it.
inline std::map<std::string, double>& worst() {
  static std::map<std::string, double> w;
  return w;
}

inline double rel_err(double got, double want) {
  if (got == want) return 0.0;
  return std::fabs(got - want) / std::max(std::fabs(want), 1e-300);
}

// |got - want| <= tol * |want| (or absolute tol when want is 0).
inline ::testing::AssertionResult near_rel(const std::string& what, double got, double want, double tol = 1e-6) {
  const double err = want == 0.0 ? std::fabs(got) : rel_err(got, want);
  const std::string quantity = what.substr(what.rfind('/') + 1);
  double& w = worst()[quantity];
  w = std::max(w, err);
  if (err <= tol) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << what << ": got " << got << ", R " << want << ", rel err " << err;
}

}  // namespace fm::stats::testing
