// A small comma-separated table reader for `facemorph study`: a header row, then one row per
// line. Cells are kept as text; numeric_column() converts one column, with empty cells and NA
// as missing (NaN). Errors are one line naming the file, line and column.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "algo/core/result.h"

namespace fm::tools {

struct CsvTable {
  std::string path;
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::vector<int> line_numbers;  // file line of each row, for messages

  int column_index(const std::string& name) const;  // -1 if absent
  // kParse when a cell is neither a number nor missing.
  Result<Eigen::VectorXd> numeric_column(const std::string& name) const;
};

// kIo (cannot open), kParse (empty file, duplicate or empty header name, ragged row).
Result<CsvTable> read_csv_table(const std::string& path);
// The same over text in memory (read_csv_table reads the file, then this); `path` names it in
// messages. Errors: kParse as above.
Result<CsvTable> parse_csv_table(std::string_view text, const std::string& path);

}  // namespace fm::tools
