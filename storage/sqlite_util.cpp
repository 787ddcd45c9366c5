#include "storage/sqlite_util.h"

#include <limits>
#include <vector>

namespace fm::storage::sql {

ErrorCode error_code_for(int rc) noexcept {
  switch (rc & 0xff) {
    case SQLITE_CORRUPT:
    case SQLITE_NOTADB:
      return ErrorCode::kCorrupt;
    case SQLITE_CONSTRAINT:
      return ErrorCode::kInvalidArgument;
    default:
      return ErrorCode::kIo;
  }
}

Error error(sqlite3* db, int rc, std::string_view op, std::string_view where) {
  std::string msg = "store: ";
  msg += op;
  msg += ": ";
  // sqlite3_errmsg describes the connection's most recent failure; without a connection (or if
  // a later call succeeded) fall back to the generic text of the code.
  const char* detail = db != nullptr && sqlite3_errcode(db) != SQLITE_OK ? sqlite3_errmsg(db) : sqlite3_errstr(rc);
  msg += detail;
  if ((rc & 0xff) == SQLITE_BUSY || (rc & 0xff) == SQLITE_LOCKED) msg += " (busy: another connection holds the lock)";
  msg += " (";
  msg += where;
  msg += ')';
  return make_error(error_code_for(rc), std::move(msg));
}

Result<Db> open_db(const std::string& path, int flags, std::string_view op) {
  sqlite3* raw = nullptr;
  const int rc = sqlite3_open_v2(path.c_str(), &raw, flags | SQLITE_OPEN_EXRESCODE | SQLITE_OPEN_NOMUTEX, nullptr);
  Db db(raw);  // closes even on failure (sqlite3_open_v2 may hand back a handle with the error)
  if (rc != SQLITE_OK) return error(db.get(), rc, op, path);
  return db;
}

Status exec(sqlite3* db, const char* sql, std::string_view op, std::string_view where) {
  const int rc = sqlite3_exec(db, sql, nullptr, nullptr, nullptr);
  if (rc != SQLITE_OK) return error(db, rc, op, where);
  return {};
}

Result<Stmt> prepare(sqlite3* db, std::string_view sql, std::string_view where) {
  sqlite3_stmt* raw = nullptr;
  const int rc = sqlite3_prepare_v3(db, sql.data(), static_cast<int>(sql.size()), SQLITE_PREPARE_PERSISTENT, &raw,
                                    nullptr);
  Stmt s(raw);
  if (rc != SQLITE_OK) return error(db, rc, "prepare", where);
  return s;
}

namespace {

// Prepares `sql`, steps once, hands the row to `read`; kIo if there is no row.
template <typename T, typename Read>
Result<T> query_one(sqlite3* db, const char* sql, std::string_view op, std::string_view where, Read read) {
  auto st = prepare(db, sql, where);
  if (!st) return std::move(st).error();
  Query q(st->get());
  const int rc = q.step();
  if (rc != SQLITE_ROW) {
    if (rc == SQLITE_DONE) return make_error(ErrorCode::kIo, "store: " + std::string(op) + ": no result (" + std::string(where) + ")");
    return error(db, rc, op, where);
  }
  return read(q);
}

}  // namespace

Result<std::int64_t> query_int(sqlite3* db, const char* sql, std::string_view op, std::string_view where) {
  return query_one<std::int64_t>(db, sql, op, where, [](const Query& q) { return q.int64(0); });
}

Result<std::string> query_text(sqlite3* db, const char* sql, std::string_view op, std::string_view where) {
  return query_one<std::string>(db, sql, op, where, [](const Query& q) { return q.text(0); });
}

Status quick_check(sqlite3* db, std::string_view where) {
  auto corrupt = [&](std::string_view what) {
    return make_error(ErrorCode::kCorrupt,
                      "store: database '" + std::string(where) + "' is corrupt: " + std::string(what));
  };
  sqlite3_stmt* raw = nullptr;
  int rc = sqlite3_prepare_v2(db, "PRAGMA quick_check", -1, &raw, nullptr);
  Stmt st(raw);
  if (rc != SQLITE_OK) {
    if (error_code_for(rc) == ErrorCode::kCorrupt) return corrupt(sqlite3_errmsg(db));
    return error(db, rc, "quick_check", where);
  }
  Query q(st.get());
  std::vector<std::string> rows;
  while ((rc = q.step()) == SQLITE_ROW && rows.size() < 2) rows.push_back(q.text(0));
  const bool failed = rc != SQLITE_ROW && rc != SQLITE_DONE;
  if (failed && error_code_for(rc) != ErrorCode::kCorrupt) return error(db, rc, "quick_check", where);
  if (!failed && rows.size() == 1 && rows[0] == "ok") return {};
  // The first problem quick_check named (it may report some, then fail with SQLITE_CORRUPT).
  if (rows.empty() || rows[0] == "ok") return corrupt(failed ? sqlite3_errmsg(db) : "quick_check returned nothing");
  std::string first = rows[0];
  for (char& c : first) {
    if (c == '\n' || c == '\r') c = ' ';  // one-line messages
  }
  return corrupt("quick_check: " + first);
}

double Query::real_or_nan(int c) const noexcept {
  return is_null(c) ? std::numeric_limits<double>::quiet_NaN() : real(c);
}

std::string Query::text(int c) const {
  const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(s_, c));
  const int n = sqlite3_column_bytes(s_, c);  // after column_text: the UTF-8 length
  if (p == nullptr) return {};
  return std::string(p, static_cast<std::size_t>(n));
}

std::optional<std::string> Query::opt_text(int c) const {
  if (is_null(c)) return std::nullopt;
  return text(c);
}

}  // namespace fm::storage::sql
