// MeasurementStore: the appliance's local record of users, scan attempts, their measurements,
// the reference values users enter, and each stored scan's mesh + landmarks (issue 15, section 3;
// STYLE G13). One SQLite database, state_dir/facemorph.db, plus content-addressed files in
// state_dir/files/. SQL and sqlite3.h never leave storage/.
//
// Durability: WAL, synchronous=FULL, one transaction per write call; a stored scan's files are
// written and fsynced before the transaction that references them commits, so after a crash a
// scan is either wholly there (rows + files with matching hashes) or absent (at most orphan
// files, which the next open() removes).
// Errors (G10): every call returns Result; messages are one line, "store: <op>: <what> (<where>)".
// Exceptions (bad_alloc, std::filesystem) are caught inside and returned as kIo; none escapes.
// Thread-safety: a MeasurementStore is one SQLite connection, for one thread at a time (it may be
// moved to another thread between calls). Any number of stores, in threads or processes, may
// use the same state_dir at once: writers queue on SQLite's lock for up to busy_timeout_ms,
// readers never wait (WAL), and file cleanup is serialised with an flock on state_dir/files.lock.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "algo/core/result.h"
#include "storage/sha256.h"

namespace fm::storage {

struct UserId {
  std::int64_t value = 0;
  friend bool operator==(UserId, UserId) = default;
};
struct ScanId {
  std::int64_t value = 0;
  friend bool operator==(ScanId, ScanId) = default;
};

struct NewUser {
  std::string display_name;            // 1..64 bytes of valid UTF-8 without control characters; unique
                                       // (case-sensitive, byte-wise); else kInvalidArgument
  std::uint32_t owner_uid = 0;         // the Unix uid that enrolled the user (authorization is the daemon's)
  std::optional<std::string> sex;      // "f" | "m"
  std::optional<int> birth_year;       // 1900..2100
  std::optional<double> height_m;      // 0.5..2.5
  friend bool operator==(const NewUser&, const NewUser&) = default;
};
struct User : NewUser {
  UserId id;
  std::int64_t created_ms = 0;         // unix ms, set by add_user
  friend bool operator==(const User&, const User&) = default;
};

struct Measurements {                  // one trusted scan's four measurements (Giorgi 2016)
  double d_eye_m = 0, morpho_e_m = 0, morpho_g_m = 0, annuli_m2 = 0, ab_m = 0;  // raw, metres / m^2
  double morpho_e = 0, morpho_g = 0, annuli = 0, ab = 0;  // normalised by D_eye (D_eye^2 for annuli)
  double lambda_nose = 0, lambda_chin = 0;                // AB parameters used
  double ab_lowest_below_chin_m = 0;                      // where the AB path runs (>0: below the chin)
  std::string geodesic_method;                            // "exact" | "dijkstra"
  friend bool operator==(const Measurements&, const Measurements&) = default;
};

enum class ScanOutcome : std::uint8_t { kStored, kRefused, kCancelled, kTimeout, kSensorLost, kFailed };
// "stored", "refused", "cancelled", "timeout", "sensor_lost", "failed" (the database and the
// protocol use these names). Thread-safe, no allocation.
const char* outcome_name(ScanOutcome outcome) noexcept;
// The inverse of outcome_name(); nullopt for any other string.
std::optional<ScanOutcome> parse_outcome(std::string_view name) noexcept;

struct NewScan {
  UserId user;
  std::int64_t time_ms = 0;            // unix ms of the capture start
  std::string sensor_model, sensor_serial;  // e.g. "kinect1", serial or recording path
  std::string software_version;        // facemorph version string
  std::string shape_model_sha256, pose_model_sha256;  // sha256_hex of the model files used, or empty
  int frames_total = 0, frames_fused = 0;            // 0 <= frames_fused <= frames_total
  double fit_rms_m = 0, fit_inlier_share = 0;        // a non-finite value is stored as "unknown"
                                                     // and read back as a quiet NaN
  bool trusted = false;                // must be true when outcome == kStored
  ScanOutcome outcome = ScanOutcome::kRefused;
  std::string reason;                  // why not trusted / failed; empty when stored
  std::string quality_json = "{}";     // the scan's full quality object (opaque, but must be valid JSON)
  std::optional<Measurements> measurements;  // present iff outcome == kStored; all values finite,
                                             // d_eye_m > 0, geodesic_method "exact" | "dijkstra"
  friend bool operator==(const NewScan&, const NewScan&) = default;
};
struct ScanFiles {                     // file bytes; an empty string means "no such file"
  std::string mesh_ply;                // stored as files/<sha256>.ply
  std::string landmarks_json;          // stored as files/<sha256>.json
};
struct Scan : NewScan {
  ScanId id;
  std::string mesh_sha256, landmarks_sha256;  // empty = none
  friend bool operator==(const Scan&, const Scan&) = default;
};

struct Reference {                     // a value the user enters (weight, waist, ...)
  std::int64_t time_ms = 0;
  std::string kind;                    // "weight" | "waist" | "neck" | "hip" | "height"
  double value = 0;                    // as entered
  std::string unit;                    // weight: "kg" | "lb"; lengths: "cm" | "m" | "in"
  double value_si = 0;                 // filled by the store: kg or m (ignored on input)
  friend bool operator==(const Reference&, const Reference&) = default;
};
// Accepted ranges, in SI units (value_si): a value outside is kInvalidArgument.
inline constexpr double kMinWeightKg = 10, kMaxWeightKg = 500;
inline constexpr double kMinWaistHipM = 0.3, kMaxWaistHipM = 3.0;  // waist, hip
inline constexpr double kMinNeckM = 0.15, kMaxNeckM = 1.0;
inline constexpr double kMinHeightM = 0.5, kMaxHeightM = 2.5;

// Test-only seam: the points inside save_scan() where StoreConfig::test_hook is called.
enum class SaveScanStep : std::uint8_t {
  kFilesWritten,    // files durable in files/, no transaction begun yet (a crash here = orphans)
  kBeforeCommit,    // rows inserted, transaction still open (a failure here rolls back)
};

struct StoreConfig {
  std::filesystem::path state_dir;     // holds facemorph.db, files/, backups/ (created if absent)
  int busy_timeout_ms = 5000;          // how long a writer waits for another connection's write lock
  // Test-only (tests/storage): called at each SaveScanStep of save_scan(); a non-ok Status makes
  // save_scan() stop right there and return that error without any clean-up, exactly as a crash
  // or an I/O error at that point would. Empty in production.
  std::function<Status(SaveScanStep)> test_hook;
};
struct OpenReport {
  int schema_version_before = 0, schema_version = 0;
  int orphans_removed = 0;
  bool orphans_checked = false;        // false: another store held files.lock, cleanup skipped
};

// The schema version this code creates and reads (PRAGMA user_version after open()).
int latest_schema_version() noexcept;

class MeasurementStore {
 public:
  // Creates state_dir (and files/, backups/) if needed, then opens or creates
  // state_dir/facemorph.db. An existing file is checked first, by reads only (checkpoint-on-
  // close off), before anything is written to it: not SQLite, or PRAGMA quick_check not "ok" -> kCorrupt (the file is left
  // exactly as it was; the message names the file and the first problem); a user_version
  // newer than latest_schema_version() -> kUnsupported (never downgraded). Then WAL,
  // synchronous=FULL, foreign_keys=ON, busy_timeout; the numbered migrations from the file's
  // version up, each in its own transaction (concurrent openers apply each step once); the
  // statements are prepared; last, files in files/ that no scan references (orphans of a crash
  // in save_scan, leftover temp files) are removed, unless another store is mid-write.
  // Errors: kCorrupt, kUnsupported, kInvalidArgument (empty state_dir, busy_timeout_ms < 0),
  // kIo (cannot create directories, open, migrate: permissions, disk full, busy).
  // Cost: O(database size) for quick_check + O(#files). `report` (optional) is filled on success.
  static Result<MeasurementStore> open(const StoreConfig& cfg, OpenReport* report = nullptr);

  // Move-only. A moved-from store may only be destroyed or assigned to; any other call is a
  // bug (FM_ASSERT aborts).
  MeasurementStore(MeasurementStore&&) noexcept;
  MeasurementStore& operator=(MeasurementStore&&) noexcept;
  MeasurementStore(const MeasurementStore&) = delete;
  MeasurementStore& operator=(const MeasurementStore&) = delete;
  ~MeasurementStore();  // noexcept: finalizes the statements and closes the connection

  // Adds a user; created_ms = now (system clock). Errors: kInvalidArgument (a field out of its
  // range, see NewUser; the name is taken), kIo.
  Result<UserId> add_user(const NewUser& u);
  // nullopt: no such user. Errors: kIo (kCorrupt if SQLite finds the file damaged).
  Result<std::optional<User>> get_user(UserId id) const;
  Result<std::optional<User>> find_user(std::string_view display_name) const;  // exact, case-sensitive
  // All users, or those enrolled by owner_uid; ordered by id.
  Result<std::vector<User>> list_users(std::optional<std::uint32_t> owner_uid = std::nullopt) const;
  // Removes the user, their scans, measurements and references (one transaction), then their
  // files that no other scan references. Returns false if there was no such user. A file that
  // cannot be removed is not an error (the rows are gone); the next open() removes it.
  Result<bool> delete_user(UserId id);

  // Stores one scan attempt, all or nothing. The files (only with a stored scan; see ScanFiles)
  // are written first as files/<sha256 hex>.ply / .json (temp file, fsync, rename, fsync of the
  // directory; content-addressed: an existing file with the right hash is reused, one with the
  // wrong hash is replaced), THEN one transaction inserts the scan row, its measurements row and
  // the hashes. On any failure no row is left; files already written stay as orphans for the
  // next open() (another scan may be reusing them, so they are not deleted here).
  // Errors: kNotFound (no such user, also when it is deleted concurrently), kInvalidArgument
  // (measurements present iff outcome == kStored; stored => trusted; files only with
  // measurements; a field out of range or non-finite; quality_json not valid JSON; a model hash
  // neither empty nor 64 lower-case hex digits), kIo.
  // Cost: O(file bytes) hashing + the fsyncs. Allocates: a temp name per file.
  Result<ScanId> save_scan(const NewScan& s, const std::optional<ScanFiles>& files);
  // nullopt: no such scan.
  Result<std::optional<Scan>> get_scan(ScanId id) const;
  // A user's scans with from_ms <= time_ms <= to_ms, oldest first (ties by id); only_stored:
  // just the ones with measurements (the history), else every attempt with its outcome and
  // reason. Errors: kNotFound (no such user), kIo.
  Result<std::vector<Scan>> list_scans(UserId user, std::int64_t from_ms, std::int64_t to_ms,
                                       bool only_stored) const;
  // Adds a reference value; returns its id. value_si is computed (lb = 0.45359237 kg,
  // in = 0.0254 m, cm = 0.01 m) and checked against the k{Min,Max}* ranges above.
  // Errors: kNotFound (no such user), kInvalidArgument (kind, unit for that kind, non-finite or
  // out-of-range value), kIo.
  Result<std::int64_t> add_reference(UserId user, const Reference& r);
  // A user's reference values with from_ms <= time_ms <= to_ms, oldest first (ties by id).
  // Errors: kNotFound (no such user), kIo.
  Result<std::vector<Reference>> list_references(UserId user, std::int64_t from_ms, std::int64_t to_ms) const;

  // Online backup (sqlite3_backup) of the whole database to `dest`, a new file created here
  // (mode 0600; an existing path -> kInvalidArgument, never overwritten; its directory must
  // exist). One backup step under one read snapshot, so the copy is consistent while other
  // connections write (they are not blocked, WAL). The copy is a self-contained rollback-
  // journal database (no -wal file needed), written as dest + ".partial", fsynced, checked with
  // quick_check on a fresh connection, then renamed to `dest` (never replacing a file) and the
  // directory fsynced: a crash leaves no half-written copy under `dest` (open() removes the
  // .partial leftovers in backups_dir()). On failure nothing is left. Returns the bytes of the copy.
  // Errors: kInvalidArgument (dest exists), kCorrupt (the copy fails quick_check), kIo.
  Result<std::uint64_t> backup_to(const std::filesystem::path& dest) const;
  // Reads every file referenced by a scan and checks that it exists and that its SHA-256
  // matches its name. Returns the number of distinct files checked; kCorrupt naming the first
  // missing or mismatching file. Cost O(total file bytes).
  Result<int> verify_files() const;
  // state_dir/files/<hash_hex>.<ext> (ext without the dot: "ply", "json"). No I/O.
  std::filesystem::path file_path(std::string_view hash_hex, std::string_view ext) const;
  // state_dir/backups (created by open()); where the daemon puts backup_to() copies.
  std::filesystem::path backups_dir() const;
  std::filesystem::path database_path() const;  // state_dir/facemorph.db
  int schema_version() const noexcept;

  struct Impl;  // opaque (storage/store_impl.h): the connection, statements and paths

 private:
  explicit MeasurementStore(std::unique_ptr<Impl> impl) noexcept;
  std::unique_ptr<Impl> impl_;
};

}  // namespace fm::storage
