// Presentation of `facemorph study` results: plain text for the terminal, and a self-contained
// HTML page (inline SVG, no external resources) with the paper's Tables 2-5, scatter plots of
// each measurement against each outcome with the least-squares line, and the path diagram.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "algo/core/result.h"
#include "algo/stats/cfa_syntax.h"
#include "tools/csv_table.h"

namespace fm::tools {

std::string study_to_text(const nlohmann::ordered_json& study);

Status write_study_report(const std::string& dir, const nlohmann::ordered_json& study, const CsvTable& table,
                          const std::vector<std::string>& features, const std::vector<std::string>& outcomes,
                          const fm::stats::CfaModel* model);

}  // namespace fm::tools
