// MeasurementStore: opening (integrity check, migrations, statements, orphan clean-up), the
// lifecycle, backup and file verification. The record operations are in store_records.cpp.
#include "storage/measurement_store.h"

#include <fcntl.h>
#include <sys/stat.h>

#include <array>
#include <cerrno>
#include <chrono>
#include <cstddef>
#include <cstdio>
#include <cstring>
#include <memory>
#include <new>
#include <set>
#include <system_error>
#include <utility>

#include "algo/core/assert.h"
#include "storage/file_ops.h"
#include "storage/migrations.h"
#include "storage/store_impl.h"

namespace fm::storage {
namespace fs = std::filesystem;

namespace {

constexpr std::string_view kSqliteMagic("SQLite format 3\0", 16);
constexpr const char* kPartialBackupSuffix = ".partial";

// The scan columns, in the order read_scan() (store_records.cpp) expects.
constexpr const char* kScanSelect =
    "SELECT s.id, s.user_id, s.time_ms, s.sensor_model, s.sensor_serial, s.software_version, "
    "s.shape_model_sha256, s.pose_model_sha256, s.frames_total, s.frames_fused, s.fit_rms_m, "
    "s.fit_inlier_share, s.trusted, s.outcome, s.reason, s.quality_json, s.mesh_sha256, s.landmarks_sha256, "
    "m.scan_id, m.d_eye_m, m.morpho_e_m, m.morpho_g_m, m.annuli_m2, m.ab_m, m.morpho_e, m.morpho_g, m.annuli, "
    "m.ab, m.lambda_nose, m.lambda_chin, m.ab_lowest_below_chin_m, m.geodesic_method "
    "FROM scans s LEFT JOIN measurements m ON m.scan_id = s.id ";

constexpr const char* kUserSelect =
    "SELECT id, display_name, owner_uid, created_ms, sex, birth_year, height_m FROM users ";

Error io_error(std::string what, int err) { return make_error(ErrorCode::kIo, with_errno("store: " + what, err)); }

Status make_directory(const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return make_error(ErrorCode::kIo, "store: cannot create directory " + quote_path(dir) + ": " + ec.message());
  if (!fs::is_directory(dir, ec)) return make_error(ErrorCode::kIo, "store: " + quote_path(dir) + " is not a directory");
  return {};
}

// A non-empty file that does not start with SQLite's magic string is not a database: kCorrupt,
// decided before SQLite may write to it. Ok for an empty file (a new database).
// The header is read through SQLite's own VFS, never with open()/close(): this process may
// already hold a connection to the file (the daemon opens one store per thread), and close() of
// any descriptor of a file drops every POSIX lock the process holds on it. Without its locks a
// WAL connection looks absent to other processes: the next one to close (an admin's sqlite3, a
// backup script) believes itself the last, checkpoints and deletes the WAL, and every later
// commit of this process goes to the unlinked WAL and is lost at the next crash (found by the
// kill campaign, tests/daemon/kill_campaign.cpp; "How To Corrupt An SQLite Database File" 2.2).
// SQLite's unix VFS defers such closes while the inode is locked.
Status check_magic(const fs::path& db_path) {
  sqlite3_vfs* vfs = sqlite3_vfs_find(nullptr);
  if (vfs == nullptr) return make_error(ErrorCode::kIo, "store: no SQLite VFS");
  std::error_code ec;
  const fs::path full = fs::absolute(db_path, ec);
  if (ec) return make_error(ErrorCode::kIo, "store: path of " + quote_path(db_path) + ": " + ec.message());
  // xOpen needs a name as SQLite makes them (URI parameters after the terminator).
  const std::unique_ptr<const char, void (*)(const char*)> name(
      sqlite3_create_filename(full.c_str(), "", "", 0, nullptr), [](const char* p) { sqlite3_free_filename(p); });
  if (!name) throw std::bad_alloc();
  auto storage = std::make_unique<std::max_align_t[]>(
      (static_cast<std::size_t>(vfs->szOsFile) + sizeof(std::max_align_t) - 1) / sizeof(std::max_align_t));
  auto* file = reinterpret_cast<sqlite3_file*>(storage.get());
  int out_flags = 0;
  int rc = vfs->xOpen(vfs, name.get(), file, SQLITE_OPEN_READONLY | SQLITE_OPEN_MAIN_DB, &out_flags);
  if (rc != SQLITE_OK) {
    if (file->pMethods != nullptr) file->pMethods->xClose(file);
    return make_error(ErrorCode::kIo, "store: open " + quote_path(db_path) + ": " + sqlite3_errstr(rc));
  }
  sqlite3_int64 size = 0;
  std::array<char, 100> header{};
  rc = file->pMethods->xFileSize(file, &size);
  if (rc == SQLITE_OK && size > 0) {
    rc = file->pMethods->xRead(file, header.data(), static_cast<int>(header.size()), 0);
    if (rc == SQLITE_IOERR_SHORT_READ) rc = SQLITE_OK;  // judged by size below
  }
  file->pMethods->xClose(file);
  if (rc != SQLITE_OK) return make_error(ErrorCode::kIo, "store: read " + quote_path(db_path) + ": " + sqlite3_errstr(rc));
  if (size == 0) return {};
  if (size < static_cast<sqlite3_int64>(header.size()) ||
      std::string_view(header.data(), kSqliteMagic.size()) != kSqliteMagic) {
    return make_error(ErrorCode::kCorrupt, "store: database " + quote_path(db_path) + " is not an SQLite database");
  }
  return {};
}

// quick_check and the schema version of an existing file, before anything may write to it:
// checkpoint-on-close is off for the duration, so a rejected file keeps its bytes (reads never
// write the main file; a hot WAL is only indexed in -shm). Returns the file's user_version.
Result<int> check_existing(const MeasurementStore::Impl& s) {
  sqlite3* db = s.db.get();
  sqlite3_db_config(db, SQLITE_DBCONFIG_NO_CKPT_ON_CLOSE, 1, nullptr);
  if (Status ok = sql::quick_check(db, s.where); !ok) return std::move(ok).error();
  auto version = sql::query_int(db, "PRAGMA user_version", "read the schema version", s.where);
  if (!version) return std::move(version).error();
  if (*version < 0) {
    return make_error(ErrorCode::kCorrupt,
                      "store: database " + quote_path(s.db_path) + " has a negative schema version " + std::to_string(*version));
  }
  if (*version > latest_schema_version()) {
    return make_error(ErrorCode::kUnsupported, "store: database " + quote_path(s.db_path) + " has schema version " +
                                                   std::to_string(*version) + ", newer than this facemorph's " +
                                                   std::to_string(latest_schema_version()) + " (never downgraded)");
  }
  sqlite3_db_config(db, SQLITE_DBCONFIG_NO_CKPT_ON_CLOSE, 0, nullptr);
  return static_cast<int>(*version);
}

// PRAGMA journal_mode=WAL. Switching a rollback-journal file needs the exclusive lock, and
// SQLite answers SQLITE_BUSY at once, without its busy handler, while another connection holds
// a lock on it (two stores opening a fresh database together): retry for busy_timeout_ms.
Status enable_wal(const MeasurementStore::Impl& s) {
  sqlite3* db = s.db.get();
  auto st = sql::prepare(db, "PRAGMA journal_mode=WAL", s.where);
  if (!st) return std::move(st).error();
  for (int waited_ms = 0;; waited_ms += 5) {
    sql::Query q(st->get());
    const int rc = q.step();
    if (rc == SQLITE_ROW) {
      const std::string mode = q.text(0);
      if (mode == "wal") return {};
      return make_error(ErrorCode::kIo, "store: set journal_mode=WAL: SQLite kept '" + mode + "' (" + s.where + ")");
    }
    if ((rc & 0xff) != SQLITE_BUSY || waited_ms >= s.cfg.busy_timeout_ms) {
      return s.sql_error(rc, "set journal_mode=WAL");
    }
    sqlite3_sleep(5);
  }
}

Status configure_connection(const MeasurementStore::Impl& s) {
  sqlite3* db = s.db.get();
  if (Status ok = enable_wal(s); !ok) return ok;
  if (Status ok = sql::exec(db, "PRAGMA synchronous=FULL; PRAGMA foreign_keys=ON;", "set pragmas", s.where); !ok) {
    return ok;
  }
  auto fk = sql::query_int(db, "PRAGMA foreign_keys", "read foreign_keys", s.where);
  if (!fk) return std::move(fk).error();
  if (*fk != 1) return make_error(ErrorCode::kUnsupported, "store: this SQLite has no foreign keys (" + s.where + ")");
  return {};
}

// One migration step in its own transaction. The version is read again under the write lock,
// so of two stores opening a fresh database at once, the second skips a step the first applied.
Status apply_migration(const MeasurementStore::Impl& s, const Migration& m) {
  sqlite3* db = s.db.get();
  const std::string op = "migrate to schema version " + std::to_string(m.version);
  if (Status ok = sql::exec(db, "BEGIN IMMEDIATE", op, s.where); !ok) return ok;
  auto fail = [&](Error e) {
    (void)sqlite3_exec(db, "ROLLBACK", nullptr, nullptr, nullptr);
    return e;
  };
  auto version = sql::query_int(db, "PRAGMA user_version", op, s.where);
  if (!version) return fail(std::move(version).error());
  if (*version >= m.version) return sql::exec(db, "COMMIT", op, s.where);
  if (*version != m.version - 1) {
    return fail(make_error(ErrorCode::kCorrupt, "store: " + op + ": database is at version " +
                                                    std::to_string(*version) + " (" + s.where + ")"));
  }
  if (Status ok = sql::exec(db, m.sql, op, s.where); !ok) return fail(std::move(ok).error());
  const std::string set_version = "PRAGMA user_version = " + std::to_string(m.version);
  if (Status ok = sql::exec(db, set_version.c_str(), op, s.where); !ok) return fail(std::move(ok).error());
  if (Status ok = sql::exec(db, "COMMIT", op, s.where); !ok) return fail(std::move(ok).error());
  return {};
}

Status migrate(MeasurementStore::Impl& s, int from_version) {
  for (const Migration& m : migrations()) {
    if (m.version <= from_version) continue;
    if (Status ok = apply_migration(s, m); !ok) return ok;
  }
  auto version = sql::query_int(s.db.get(), "PRAGMA user_version", "read the schema version", s.where);
  if (!version) return std::move(version).error();
  if (*version != latest_schema_version()) {
    return make_error(ErrorCode::kUnsupported, "store: database is at schema version " + std::to_string(*version) +
                                                   " after migration, expected " +
                                                   std::to_string(latest_schema_version()) + " (" + s.where + ")");
  }
  s.schema_version = static_cast<int>(*version);
  return {};
}

Status prepare_all(MeasurementStore::Impl& s) {
  const std::string scan_select = kScanSelect;
  const std::string user_select = kUserSelect;
  const std::pair<sql::Stmt*, std::string> all[] = {
      {&s.st.begin, "BEGIN IMMEDIATE"},
      {&s.st.commit, "COMMIT"},
      {&s.st.rollback, "ROLLBACK"},
      {&s.st.insert_user,
       "INSERT INTO users (display_name, owner_uid, created_ms, sex, birth_year, height_m) VALUES (?1, ?2, ?3, ?4, ?5, ?6)"},
      {&s.st.get_user, user_select + "WHERE id = ?1"},
      {&s.st.find_user, user_select + "WHERE display_name = ?1"},
      {&s.st.list_users, user_select + "WHERE ?1 IS NULL OR owner_uid = ?1 ORDER BY id"},
      {&s.st.user_exists, "SELECT 1 FROM users WHERE id = ?1"},
      {&s.st.delete_user, "DELETE FROM users WHERE id = ?1"},
      {&s.st.user_files,
       "SELECT mesh_sha256, landmarks_sha256 FROM scans WHERE user_id = ?1 AND "
       "(mesh_sha256 IS NOT NULL OR landmarks_sha256 IS NOT NULL)"},
      {&s.st.mesh_referenced, "SELECT 1 FROM scans WHERE mesh_sha256 = ?1 LIMIT 1"},
      {&s.st.landmarks_referenced, "SELECT 1 FROM scans WHERE landmarks_sha256 = ?1 LIMIT 1"},
      {&s.st.referenced_files,
       "SELECT mesh_sha256, 'ply' FROM scans WHERE mesh_sha256 IS NOT NULL UNION "
       "SELECT landmarks_sha256, 'json' FROM scans WHERE landmarks_sha256 IS NOT NULL ORDER BY 1, 2"},
      {&s.st.insert_scan,
       "INSERT INTO scans (user_id, time_ms, sensor_model, sensor_serial, software_version, shape_model_sha256, "
       "pose_model_sha256, frames_total, frames_fused, fit_rms_m, fit_inlier_share, trusted, outcome, reason, "
       "quality_json, mesh_sha256, landmarks_sha256) "
       "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17)"},
      {&s.st.insert_measurements,
       "INSERT INTO measurements (scan_id, d_eye_m, morpho_e_m, morpho_g_m, annuli_m2, ab_m, morpho_e, morpho_g, "
       "annuli, ab, lambda_nose, lambda_chin, ab_lowest_below_chin_m, geodesic_method) "
       "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14)"},
      {&s.st.get_scan, scan_select + "WHERE s.id = ?1"},
      {&s.st.list_scans, scan_select +
                             "WHERE s.user_id = ?1 AND s.time_ms BETWEEN ?2 AND ?3 AND (?4 = 0 OR m.scan_id IS NOT NULL) "
                             "ORDER BY s.time_ms, s.id"},
      {&s.st.json_valid, "SELECT json_valid(?1)"},
      {&s.st.insert_reference,
       "INSERT INTO reference_values (user_id, time_ms, kind, value, unit, value_si) VALUES (?1, ?2, ?3, ?4, ?5, ?6)"},
      {&s.st.list_references,
       "SELECT time_ms, kind, value, unit, value_si FROM reference_values "
       "WHERE user_id = ?1 AND time_ms BETWEEN ?2 AND ?3 ORDER BY time_ms, id"},
  };
  for (const auto& [stmt, text] : all) {
    auto prepared = sql::prepare(s.db.get(), text, s.where);
    if (!prepared) return std::move(prepared).error();
    *stmt = std::move(prepared).value();
  }
  return {};
}

// Removes what backups interrupted by a crash left in backups/ (best effort: never a whole copy).
void remove_partial_backups(const fs::path& dir) {
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().native();
    // The copy is in WAL mode until it is converted, so a crash may leave its -wal and -shm too.
    const std::size_t at = name.rfind(kPartialBackupSuffix);
    if (at == std::string::npos || at == 0) continue;
    const std::string_view rest = std::string_view(name).substr(at + std::strlen(kPartialBackupSuffix));
    if (rest.empty() || rest == "-journal" || rest == "-wal" || rest == "-shm") (void)file_ops().unlink(it->path().c_str());
  }
}

// Removes every entry of files/ that no scan references (a crash between the files and the
// commit, a temp file of an interrupted write, a file delete_user could not remove). Skipped
// when another store holds files.lock, i.e. is between writing files and committing.
Result<int> remove_orphans(const MeasurementStore::Impl& s, bool& checked) {
  checked = false;
  auto lock = FileLock::try_acquire(s.lock_fd.get(), FileLock::Mode::kExclusive, "files.lock");
  if (!lock) return std::move(lock).error();
  if (!lock->held()) return 0;
  std::set<std::string> referenced;
  {
    sql::Query q(s.st.referenced_files.get());
    int rc;
    while ((rc = q.step()) == SQLITE_ROW) referenced.insert(q.text(0) + "." + q.text(1));
    if (rc != SQLITE_DONE) return s.sql_error(rc, "list the referenced files");
  }
  int removed = 0;
  std::error_code ec;
  for (fs::directory_iterator it(s.files_dir, ec), end; !ec && it != end; it.increment(ec)) {
    const fs::file_status st = it->symlink_status(ec);
    if (ec || fs::is_directory(st)) continue;  // leave directories alone
    if (referenced.count(it->path().filename().native()) > 0) continue;
    if (file_ops().unlink(it->path().c_str()) != 0) return io_error("remove orphan " + quote_path(it->path()), errno);
    ++removed;
  }
  if (ec) return make_error(ErrorCode::kIo, "store: list " + quote_path(s.files_dir) + ": " + ec.message());
  if (removed > 0) {
    if (Status ok = sync_directory(s.files_dir); !ok) return std::move(ok).error();
  }
  checked = true;
  return removed;
}

Status open_lock_file(MeasurementStore::Impl& s) {
  const fs::path lock_path = s.cfg.state_dir / "files.lock";
  s.lock_fd = UniqueFd(file_ops().open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0600));
  if (s.lock_fd.get() < 0) return io_error("open " + quote_path(lock_path), errno);
  return {};
}

Result<std::unique_ptr<MeasurementStore::Impl>> open_impl(const StoreConfig& cfg, OpenReport* report) {
  if (cfg.state_dir.empty()) return make_error(ErrorCode::kInvalidArgument, "store: open: state_dir is empty");
  if (cfg.busy_timeout_ms < 0) return make_error(ErrorCode::kInvalidArgument, "store: open: busy_timeout_ms < 0");
  auto s = std::make_unique<MeasurementStore::Impl>();
  s->cfg = cfg;
  s->db_path = cfg.state_dir / "facemorph.db";
  s->files_dir = cfg.state_dir / "files";
  s->backups_dir = cfg.state_dir / "backups";
  s->where = s->db_path.native();
  for (const fs::path& dir : {cfg.state_dir, s->files_dir, s->backups_dir}) {
    if (Status ok = make_directory(dir); !ok) return std::move(ok).error();
  }
  (void)sync_directory(cfg.state_dir);  // best effort: the new subdirectories' entries

  std::error_code ec;
  const bool existed = fs::exists(fs::symlink_status(s->db_path, ec));
  if (existed) {
    if (Status ok = check_magic(s->db_path); !ok) return std::move(ok).error();
  }
  auto db = sql::open_db(s->where, existed ? SQLITE_OPEN_READWRITE : SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE,
                         "open");
  if (!db) return std::move(db).error();
  s->db = std::move(db).value();
  sqlite3_busy_timeout(s->db.get(), cfg.busy_timeout_ms);
  sqlite3_extended_result_codes(s->db.get(), 1);

  int version_before = 0;
  if (existed) {
    auto v = check_existing(*s);
    if (!v) return std::move(v).error();
    version_before = *v;
  }
  if (Status ok = configure_connection(*s); !ok) return std::move(ok).error();
  if (Status ok = migrate(*s, version_before); !ok) return std::move(ok).error();
  if (!existed) (void)sync_directory(cfg.state_dir);  // best effort: the new database's entry
  if (Status ok = prepare_all(*s); !ok) return std::move(ok).error();
  if (Status ok = open_lock_file(*s); !ok) return std::move(ok).error();
  remove_partial_backups(s->backups_dir);
  bool checked = false;
  auto removed = remove_orphans(*s, checked);
  if (!removed) return std::move(removed).error();
  if (report != nullptr) {
    *report = OpenReport{version_before, s->schema_version, *removed, checked};
  }
  return s;
}

}  // namespace

std::int64_t now_ms() noexcept {
  using namespace std::chrono;
  return duration_cast<milliseconds>(system_clock::now().time_since_epoch()).count();
}

Status MeasurementStore::Impl::run(sqlite3_stmt* stmt, std::string_view op) const {
  sql::Query q(stmt);
  const int rc = q.step();
  if (rc != SQLITE_DONE && rc != SQLITE_ROW) return sql_error(rc, op);
  return {};
}

WriteTransaction::~WriteTransaction() {
  if (active_ && sqlite3_get_autocommit(s_.db.get()) == 0) {
    sql::Query q(s_.st.rollback.get());
    (void)q.step();
  }
}

Status WriteTransaction::begin(std::string_view op) {
  if (Status ok = s_.run(s_.st.begin.get(), op); !ok) return ok;
  active_ = true;
  return {};
}

Status WriteTransaction::commit(std::string_view op) {
  if (Status ok = s_.run(s_.st.commit.get(), op); !ok) return ok;  // the destructor rolls back
  active_ = false;
  return {};
}

int latest_schema_version() noexcept { return migrations().back().version; }

Result<MeasurementStore> MeasurementStore::open(const StoreConfig& cfg, OpenReport* report) {
  return guarded("open", [&]() -> Result<MeasurementStore> {
    auto impl = open_impl(cfg, report);
    if (!impl) return std::move(impl).error();
    return MeasurementStore(std::move(impl).value());
  });
}

MeasurementStore::MeasurementStore(std::unique_ptr<Impl> impl) noexcept : impl_(std::move(impl)) {}
MeasurementStore::MeasurementStore(MeasurementStore&&) noexcept = default;
MeasurementStore& MeasurementStore::operator=(MeasurementStore&&) noexcept = default;
MeasurementStore::~MeasurementStore() = default;

fs::path MeasurementStore::file_path(std::string_view hash_hex, std::string_view ext) const {
  FM_ASSERT(impl_ != nullptr, "use of a moved-from MeasurementStore");
  std::string name(hash_hex);
  name += '.';
  name += ext;
  return impl_->files_dir / name;
}

fs::path MeasurementStore::backups_dir() const {
  FM_ASSERT(impl_ != nullptr, "use of a moved-from MeasurementStore");
  return impl_->backups_dir;
}

fs::path MeasurementStore::database_path() const {
  FM_ASSERT(impl_ != nullptr, "use of a moved-from MeasurementStore");
  return impl_->db_path;
}

int MeasurementStore::schema_version() const noexcept { return impl_ != nullptr ? impl_->schema_version : 0; }

Result<int> MeasurementStore::verify_files() const {
  FM_ASSERT(impl_ != nullptr, "use of a moved-from MeasurementStore");
  return guarded("verify_files", [&]() -> Result<int> {
    const Impl& s = *impl_;
    std::vector<std::pair<std::string, std::string>> files;
    {
      sql::Query q(s.st.referenced_files.get());
      int rc;
      while ((rc = q.step()) == SQLITE_ROW) files.emplace_back(q.text(0), q.text(1));
      if (rc != SQLITE_DONE) return s.sql_error(rc, "verify_files");
    }
    for (const auto& [hash, ext] : files) {
      const fs::path path = file_path(hash, ext);
      auto got = hash_file(path);
      if (!got) {
        if (got.error().code == ErrorCode::kNotFound) {
          return make_error(ErrorCode::kCorrupt, "store: verify_files: scan file " + quote_path(path) + " is missing");
        }
        return std::move(got).error();
      }
      if (*got != hash) {
        return make_error(ErrorCode::kCorrupt,
                          "store: verify_files: scan file " + quote_path(path) + " does not match its SHA-256 (has " + *got + ")");
      }
    }
    return static_cast<int>(files.size());
  });
}

namespace {

// Removes a backup destination this call created, unless released.
class CreatedFile {
 public:
  explicit CreatedFile(fs::path p) : path_(std::move(p)) {}
  ~CreatedFile() {
    if (path_.empty()) return;
    for (const char* suffix : {"", "-journal", "-wal", "-shm"}) (void)file_ops().unlink((path_.native() + suffix).c_str());
  }
  CreatedFile(const CreatedFile&) = delete;
  CreatedFile& operator=(const CreatedFile&) = delete;
  void release() noexcept { path_.clear(); }

 private:
  fs::path path_;
};

struct BackupCloser {
  void operator()(sqlite3_backup* b) const noexcept { sqlite3_backup_finish(b); }
};

// Copies every page of `src` into `dest_db` in one step (one read snapshot of the source), then
// makes the copy a rollback-journal database so it is a single self-contained file.
Status copy_database(sqlite3* src, sqlite3* dest_db, const std::string& dest, int busy_timeout_ms) {
  std::unique_ptr<sqlite3_backup, BackupCloser> b(sqlite3_backup_init(dest_db, "main", src, "main"));
  if (!b) return sql::error(dest_db, sqlite3_errcode(dest_db), "backup: init", dest);
  int rc;
  int waited_ms = 0;
  while ((rc = sqlite3_backup_step(b.get(), -1)) == SQLITE_BUSY || rc == SQLITE_LOCKED) {
    if (waited_ms >= busy_timeout_ms) break;
    sqlite3_sleep(10);
    waited_ms += 10;
  }
  if (rc != SQLITE_DONE) return sql::error(dest_db, rc, "backup: copy", dest);
  rc = sqlite3_backup_finish(b.release());
  if (rc != SQLITE_OK) return sql::error(dest_db, rc, "backup: finish", dest);
  auto mode = sql::query_text(dest_db, "PRAGMA journal_mode=DELETE", "backup: set journal_mode", dest);
  if (!mode) return std::move(mode).error();
  return {};
}

}  // namespace

Result<std::uint64_t> MeasurementStore::backup_to(const fs::path& dest) const {
  FM_ASSERT(impl_ != nullptr, "use of a moved-from MeasurementStore");
  return guarded("backup", [&]() -> Result<std::uint64_t> {
    const Impl& s = *impl_;
    std::error_code ec;
    if (fs::exists(fs::symlink_status(dest, ec))) {
      return make_error(ErrorCode::kInvalidArgument, "store: backup: " + quote_path(dest) + " already exists (never overwritten)");
    }
    // Written under dest.partial and renamed when whole: a crash never leaves a half-written copy
    // under the final name (what a .partial holds is never a finished backup: removed here and by open()).
    const fs::path partial = dest.native() + kPartialBackupSuffix;
    const FileOps& ops = file_ops();
    for (const char* suffix : {"", "-journal", "-wal", "-shm"}) (void)ops.unlink((partial.native() + suffix).c_str());
    const int fd = ops.open(partial.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC | O_NOFOLLOW, 0600);
    if (fd < 0) return io_error("backup: create " + quote_path(partial), errno);
    ops.close(fd);
    CreatedFile created(partial);
    {
      auto dest_db = sql::open_db(partial.native(), SQLITE_OPEN_READWRITE, "backup: open");
      if (!dest_db) return std::move(dest_db).error();
      if (Status ok = copy_database(s.db.get(), dest_db->get(), partial.native(), s.cfg.busy_timeout_ms); !ok) {
        return std::move(ok).error();
      }
      const int rc = sqlite3_close(dest_db->release());
      if (rc != SQLITE_OK) return sql::error(nullptr, rc, "backup: close", partial.native());
    }
    if (Status ok = sync_file(partial); !ok) return std::move(ok).error();
    {
      auto check_db = sql::open_db(partial.native(), SQLITE_OPEN_READONLY, "backup: reopen");
      if (!check_db) return std::move(check_db).error();
      if (Status ok = sql::quick_check(check_db->get(), partial.native()); !ok) return std::move(ok).error();
    }
    if (ops.rename(partial.c_str(), dest.c_str(), RENAME_NOREPLACE) != 0) {
      if (errno == EEXIST) {
        return make_error(ErrorCode::kInvalidArgument, "store: backup: " + quote_path(dest) + " already exists (never overwritten)");
      }
      return io_error("backup: rename to " + quote_path(dest), errno);
    }
    created.release();
    if (Status ok = sync_directory(dest.has_parent_path() ? dest.parent_path() : fs::path(".")); !ok) {
      return std::move(ok).error();
    }
    const std::uintmax_t bytes = fs::file_size(dest, ec);
    if (ec) return make_error(ErrorCode::kIo, "store: backup: size of " + quote_path(dest) + ": " + ec.message());
    return static_cast<std::uint64_t>(bytes);
  });
}

}  // namespace fm::storage
