// MeasurementStore's state and shared helpers, internal to storage/.
#pragma once

#include <exception>
#include <filesystem>
#include <string>
#include <string_view>

#include "storage/content_files.h"
#include "storage/measurement_store.h"
#include "storage/sqlite_util.h"

namespace fm::storage {

// Every statement a store runs after open(), prepared once there (STYLE G13).
struct Statements {
  sql::Stmt begin, commit, rollback;
  sql::Stmt insert_user, get_user, find_user, list_users, user_exists, delete_user, user_files;
  sql::Stmt mesh_referenced, landmarks_referenced, referenced_files;
  sql::Stmt insert_scan, insert_measurements, get_scan, list_scans, json_valid;
  sql::Stmt insert_reference, list_references;
};

struct MeasurementStore::Impl {
  StoreConfig cfg;
  std::filesystem::path db_path, files_dir, backups_dir;
  std::string where;       // db_path as text, for messages
  sql::Db db;              // declared before `st`: statements are finalized first
  Statements st;
  UniqueFd lock_fd;        // state_dir/files.lock (FileLock)
  int schema_version = 0;

  // "store: <op>: <sqlite message> (<db path>)" for the connection's last failure.
  Error sql_error(int rc, std::string_view op) const { return sql::error(db.get(), rc, op, where); }
  // Steps a statement that returns no rows to completion.
  Status run(sqlite3_stmt* s, std::string_view op) const;
};

// A write transaction (BEGIN IMMEDIATE: the write lock is taken up front, so a writer waits up
// to busy_timeout for another and never fails half-way on a lock upgrade). Rolls back on
// destruction unless committed.
class WriteTransaction {
 public:
  explicit WriteTransaction(const MeasurementStore::Impl& s) noexcept : s_(s) {}
  ~WriteTransaction();
  WriteTransaction(const WriteTransaction&) = delete;
  WriteTransaction& operator=(const WriteTransaction&) = delete;
  Status begin(std::string_view op);
  Status commit(std::string_view op);

 private:
  const MeasurementStore::Impl& s_;
  bool active_ = false;
};

// Runs `f` (returning Result<T>), converting any exception (bad_alloc, filesystem_error) to a
// kIo error: nothing escapes a public call (STYLE G10.3).
template <typename F>
auto guarded(std::string_view op, F&& f) noexcept -> decltype(f()) {
  try {
    return f();
  } catch (const std::exception& e) {
    return make_error(ErrorCode::kIo, "store: " + std::string(op) + ": " + e.what());
  } catch (...) {
    return make_error(ErrorCode::kIo, "store: " + std::string(op) + ": unknown exception");
  }
}

std::int64_t now_ms() noexcept;

}  // namespace fm::storage
