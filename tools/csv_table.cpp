#include "tools/csv_table.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <limits>

namespace fm::tools {
namespace {

std::string trim(const std::string& s) {
  std::size_t a = 0, b = s.size();
  while (a < b && (s[a] == ' ' || s[a] == '\t' || s[a] == '\r')) ++a;
  while (b > a && (s[b - 1] == ' ' || s[b - 1] == '\t' || s[b - 1] == '\r')) --b;
  std::string t = s.substr(a, b - a);
  if (t.size() >= 2 && t.front() == '"' && t.back() == '"') t = t.substr(1, t.size() - 2);
  return t;
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> cells;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    cells.push_back(trim(line.substr(start, comma == std::string::npos ? std::string::npos : comma - start)));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return cells;
}

bool blank(const std::string& line) { return line.find_first_not_of(" \t\r") == std::string::npos; }

}  // namespace

int CsvTable::column_index(const std::string& name) const {
  for (std::size_t i = 0; i < header.size(); ++i)
    if (header[i] == name) return static_cast<int>(i);
  return -1;
}

Result<Eigen::VectorXd> CsvTable::numeric_column(const std::string& name) const {
  const int c = column_index(name);
  if (c < 0) return make_error(ErrorCode::kNotFound, "csv " + path + ": no column \"" + name + "\"");
  Eigen::VectorXd v(static_cast<Eigen::Index>(rows.size()));
  for (std::size_t r = 0; r < rows.size(); ++r) {
    const std::string& cell = rows[r][static_cast<std::size_t>(c)];
    double x = std::numeric_limits<double>::quiet_NaN();
    if (!cell.empty() && cell != "NA") {
      char* end = nullptr;
      errno = 0;
      x = std::strtod(cell.c_str(), &end);
      if (end == cell.c_str() || *end != '\0' || errno == ERANGE || !std::isfinite(x)) {
        return make_error(ErrorCode::kParse, "csv " + path + " line " + std::to_string(line_numbers[r]) + ", column \"" + name +
                                                 "\": \"" + cell + "\" is not a number");
      }
    }
    v[static_cast<Eigen::Index>(r)] = x;
  }
  return v;
}

Result<CsvTable> parse_csv_table(std::string_view text, const std::string& path) {
  CsvTable t;
  t.path = path;
  int line_no = 0;
  std::size_t start = 0;
  while (start < text.size()) {  // lines as std::getline gives them: a last line without '\n' too
    const std::size_t nl = text.find('\n', start);
    const std::string line(text.substr(start, nl == std::string_view::npos ? std::string_view::npos : nl - start));
    start = nl == std::string_view::npos ? text.size() : nl + 1;
    ++line_no;
    if (blank(line)) continue;
    if (t.header.empty()) {
      t.header = split(line);
      for (std::size_t i = 0; i < t.header.size(); ++i) {
        if (t.header[i].empty()) return make_error(ErrorCode::kParse, "csv " + path + ": empty column name in the header");
        for (std::size_t j = 0; j < i; ++j)
          if (t.header[j] == t.header[i]) {
            return make_error(ErrorCode::kParse, "csv " + path + ": column \"" + t.header[i] + "\" appears twice");
          }
      }
      continue;
    }
    auto cells = split(line);
    if (cells.size() != t.header.size()) {
      return make_error(ErrorCode::kParse, "csv " + path + " line " + std::to_string(line_no) + ": " +
                                               std::to_string(cells.size()) + " cells, the header has " +
                                               std::to_string(t.header.size()));
    }
    t.rows.push_back(std::move(cells));
    t.line_numbers.push_back(line_no);
  }
  if (t.header.empty()) return make_error(ErrorCode::kParse, "csv " + path + ": empty file (no header row)");
  return t;
}

Result<CsvTable> read_csv_table(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return make_error(ErrorCode::kIo, "csv " + path + ": cannot open");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) return make_error(ErrorCode::kIo, "csv " + path + ": read error");
  return parse_csv_table(text, path);
}

}  // namespace fm::tools
