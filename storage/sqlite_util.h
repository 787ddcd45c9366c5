// Thin RAII over the SQLite C API, internal to storage/ (the only place that includes sqlite3.h).
#pragma once

#include <sqlite3.h>

#include <cmath>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "algo/core/result.h"

namespace fm::storage::sql {

struct DbCloser {
  void operator()(sqlite3* db) const noexcept { sqlite3_close_v2(db); }
};
using Db = std::unique_ptr<sqlite3, DbCloser>;

struct StmtFinalizer {
  void operator()(sqlite3_stmt* s) const noexcept { sqlite3_finalize(s); }
};
using Stmt = std::unique_ptr<sqlite3_stmt, StmtFinalizer>;

// The ErrorCode for an SQLite result code: CORRUPT/NOTADB -> kCorrupt, CONSTRAINT ->
// kInvalidArgument, everything else (BUSY, IOERR, FULL, CANTOPEN, NOMEM, ...) -> kIo.
ErrorCode error_code_for(int rc) noexcept;

// "store: <op>: <sqlite3_errmsg> (<where>)" with the code from error_code_for(rc).
Error error(sqlite3* db, int rc, std::string_view op, std::string_view where);

// Opens `path` with `flags` (SQLITE_OPEN_EXRESCODE and NOMUTEX are added).
Result<Db> open_db(const std::string& path, int flags, std::string_view op);

// Runs one or more statements without results (sqlite3_exec).
Status exec(sqlite3* db, const char* sql, std::string_view op, std::string_view where);

// Runs a statement that returns a single row with a single integer / text column.
Result<std::int64_t> query_int(sqlite3* db, const char* sql, std::string_view op, std::string_view where);
Result<std::string> query_text(sqlite3* db, const char* sql, std::string_view op, std::string_view where);

// Runs PRAGMA quick_check. Ok when SQLite answers the single row "ok"; else kCorrupt naming
// `where` and the first problem (also when SQLite reports SQLITE_CORRUPT / SQLITE_NOTADB).
Status quick_check(sqlite3* db, std::string_view where);

Result<Stmt> prepare(sqlite3* db, std::string_view sql, std::string_view where);

// One use of a prepared statement: bind, step, read columns; reset and clear_bindings when it
// goes out of scope (so a SELECT never keeps its read snapshot open). Text is bound with
// SQLITE_STATIC: the bound strings must outlive the Query, which a Query on the stack inside
// the call that owns them guarantees.
class Query {
 public:
  explicit Query(sqlite3_stmt* s) noexcept : s_(s) {}
  ~Query() {
    sqlite3_reset(s_);
    sqlite3_clear_bindings(s_);
  }
  Query(const Query&) = delete;
  Query& operator=(const Query&) = delete;

  Query& bind(int i, std::int64_t v) noexcept { return note(sqlite3_bind_int64(s_, i, v)); }
  Query& bind(int i, int v) noexcept { return note(sqlite3_bind_int64(s_, i, v)); }
  Query& bind(int i, double v) noexcept { return note(sqlite3_bind_double(s_, i, v)); }
  Query& bind(int i, std::string_view v) noexcept {
    // A null data pointer would bind NULL, not the empty string.
    return note(sqlite3_bind_text64(s_, i, v.data() != nullptr ? v.data() : "", v.size(), SQLITE_STATIC, SQLITE_UTF8));
  }
  Query& bind_null(int i) noexcept { return note(sqlite3_bind_null(s_, i)); }
  // A non-finite double, or nullopt, binds NULL.
  Query& bind_finite_or_null(int i, double v) noexcept { return std::isfinite(v) ? bind(i, v) : bind_null(i); }
  template <typename T>
  Query& bind(int i, const std::optional<T>& v) noexcept {
    return v ? bind(i, *v) : bind_null(i);
  }
  Query& bind_hash_or_null(int i, std::string_view hex) noexcept { return hex.empty() ? bind_null(i) : bind(i, hex); }

  // SQLITE_ROW, SQLITE_DONE or an error code (a failed bind is reported here).
  int step() noexcept { return bind_rc_ != SQLITE_OK ? bind_rc_ : sqlite3_step(s_); }

  bool is_null(int c) const noexcept { return sqlite3_column_type(s_, c) == SQLITE_NULL; }
  std::int64_t int64(int c) const noexcept { return sqlite3_column_int64(s_, c); }
  double real(int c) const noexcept { return sqlite3_column_double(s_, c); }
  double real_or_nan(int c) const noexcept;
  std::string text(int c) const;
  std::optional<std::string> opt_text(int c) const;

 private:
  Query& note(int rc) noexcept {
    if (bind_rc_ == SQLITE_OK) bind_rc_ = rc;
    return *this;
  }
  sqlite3_stmt* s_;
  int bind_rc_ = SQLITE_OK;
};

}  // namespace fm::storage::sql
