// The study CSV (tools/csv_table.h parse_csv_table, read_csv_table's parser), then every
// column through numeric_column().
#include "tests/fuzz/fuzz_target.h"
#include "tools/csv_table.h"

FM_FUZZ_TARGET(csv) {
  using namespace fm;
  const Result<tools::CsvTable> t = tools::parse_csv_table(fuzz::as_text(data, size), "fuzz.csv");
  if (!t) {
    FM_FUZZ_CHECK(fuzz::one_line(t.error().message));
    return 0;
  }
  FM_FUZZ_CHECK(!t->header.empty() && t->rows.size() == t->line_numbers.size());
  for (const auto& row : t->rows) FM_FUZZ_CHECK(row.size() == t->header.size());
  for (const std::string& name : t->header) {
    const Result<Eigen::VectorXd> col = t->numeric_column(name);
    if (col) {
      FM_FUZZ_CHECK(static_cast<std::size_t>(col->size()) == t->rows.size());
    } else {
      FM_FUZZ_CHECK(fuzz::one_line(col.error().message));
    }
  }
  return 0;
}
