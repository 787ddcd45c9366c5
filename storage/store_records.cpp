// MeasurementStore's record operations: users, scans (with their files), reference values.
#include <algorithm>
#include <array>
#include <cmath>
#include <set>
#include <utility>

#include "algo/core/assert.h"
#include "storage/file_ops.h"
#include "storage/measurement_store.h"
#include "storage/store_impl.h"

namespace fm::storage {
namespace fs = std::filesystem;

namespace {

constexpr std::array<const char*, 6> kOutcomeNames = {"stored", "refused", "cancelled", "timeout", "sensor_lost", "failed"};

Error invalid(std::string_view op, std::string what) {
  return make_error(ErrorCode::kInvalidArgument, "store: " + std::string(op) + ": " + std::move(what));
}

// Valid UTF-8 (no overlong forms, surrogates or code points past U+10FFFF) without C0/C1
// control characters or DEL: names end up in tables, CSV and log lines.
bool is_printable_utf8(std::string_view s) noexcept {
  std::size_t i = 0;
  while (i < s.size()) {
    const auto c = static_cast<unsigned char>(s[i]);
    if (c < 0x80) {
      if (c < 0x20 || c == 0x7f) return false;
      ++i;
      continue;
    }
    int len = 0;
    std::uint32_t cp = 0;
    if (c >= 0xc2 && c <= 0xdf) {
      len = 2;
      cp = c & 0x1fu;
    } else if (c >= 0xe0 && c <= 0xef) {
      len = 3;
      cp = c & 0x0fu;
    } else if (c >= 0xf0 && c <= 0xf4) {
      len = 4;
      cp = c & 0x07u;
    } else {
      return false;
    }
    if (i + static_cast<std::size_t>(len) > s.size()) return false;
    for (int k = 1; k < len; ++k) {
      const auto cc = static_cast<unsigned char>(s[i + static_cast<std::size_t>(k)]);
      if ((cc & 0xc0) != 0x80) return false;
      cp = (cp << 6) | (cc & 0x3fu);
    }
    const bool overlong = (len == 3 && cp < 0x800) || (len == 4 && cp < 0x10000);
    if (overlong || cp > 0x10ffff || (cp >= 0xd800 && cp <= 0xdfff) || (cp >= 0x80 && cp <= 0x9f)) return false;
    i += static_cast<std::size_t>(len);
  }
  return true;
}

Status validate_user(const NewUser& u) {
  constexpr std::string_view op = "add_user";
  if (u.display_name.empty() || u.display_name.size() > 64) {
    return invalid(op, "display name must be 1..64 bytes, got " + std::to_string(u.display_name.size()));
  }
  if (!is_printable_utf8(u.display_name)) {
    return invalid(op, "display name is not printable UTF-8 (control characters or invalid bytes)");
  }
  if (u.sex && *u.sex != "f" && *u.sex != "m") return invalid(op, "sex must be \"f\" or \"m\", got \"" + *u.sex + "\"");
  if (u.birth_year && (*u.birth_year < 1900 || *u.birth_year > 2100)) {
    return invalid(op, "birth year " + std::to_string(*u.birth_year) + " is outside 1900..2100");
  }
  if (u.height_m && !(*u.height_m >= kMinHeightM && *u.height_m <= kMaxHeightM)) {
    return invalid(op, "height " + std::to_string(*u.height_m) + " m is outside 0.5..2.5 m");
  }
  return {};
}

User read_user(const sql::Query& q) {
  User u;
  u.id = UserId{q.int64(0)};
  u.display_name = q.text(1);
  u.owner_uid = static_cast<std::uint32_t>(q.int64(2));
  u.created_ms = q.int64(3);
  u.sex = q.opt_text(4);
  if (!q.is_null(5)) u.birth_year = static_cast<int>(q.int64(5));
  if (!q.is_null(6)) u.height_m = q.real(6);
  return u;
}

Status validate_measurements(const Measurements& m) {
  constexpr std::string_view op = "save_scan";
  const std::pair<const char*, double> values[] = {
      {"d_eye_m", m.d_eye_m},         {"morpho_e_m", m.morpho_e_m},   {"morpho_g_m", m.morpho_g_m},
      {"annuli_m2", m.annuli_m2},     {"ab_m", m.ab_m},               {"morpho_e", m.morpho_e},
      {"morpho_g", m.morpho_g},       {"annuli", m.annuli},           {"ab", m.ab},
      {"lambda_nose", m.lambda_nose}, {"lambda_chin", m.lambda_chin}, {"ab_lowest_below_chin_m", m.ab_lowest_below_chin_m}};
  for (const auto& [name, v] : values) {
    if (!std::isfinite(v)) return invalid(op, std::string("measurement ") + name + " is not finite");
  }
  if (!(m.d_eye_m > 0)) return invalid(op, "measurement d_eye_m must be > 0");
  if (m.geodesic_method != "exact" && m.geodesic_method != "dijkstra") {
    return invalid(op, "geodesic_method must be \"exact\" or \"dijkstra\", got \"" + m.geodesic_method + "\"");
  }
  return {};
}

Status validate_scan(const NewScan& s, const std::optional<ScanFiles>& files) {
  constexpr std::string_view op = "save_scan";
  const bool stored = s.outcome == ScanOutcome::kStored;
  if (static_cast<std::size_t>(s.outcome) >= kOutcomeNames.size()) return invalid(op, "unknown outcome");
  if (stored != s.measurements.has_value()) {
    return invalid(op, stored ? "a stored scan needs its measurements"
                              : std::string("a scan with outcome '") + outcome_name(s.outcome) + "' has no measurements");
  }
  if (stored && !s.trusted) return invalid(op, "a stored scan must be trusted");
  if (files && !s.measurements) return invalid(op, "files come only with a stored scan's measurements");
  if (s.frames_total < 0 || s.frames_fused < 0 || s.frames_fused > s.frames_total) {
    return invalid(op, "frames: need 0 <= fused (" + std::to_string(s.frames_fused) + ") <= total (" +
                           std::to_string(s.frames_total) + ")");
  }
  for (const auto& [name, hex] : {std::pair{"shape_model_sha256", &s.shape_model_sha256},
                                  std::pair{"pose_model_sha256", &s.pose_model_sha256}}) {
    if (!hex->empty() && !is_sha256_hex(*hex)) {
      return invalid(op, std::string(name) + " must be empty or 64 lower-case hex digits");
    }
  }
  if (s.measurements) return validate_measurements(*s.measurements);
  return {};
}

Result<bool> user_exists(const MeasurementStore::Impl& s, UserId id, std::string_view op) {
  sql::Query q(s.st.user_exists.get());
  q.bind(1, id.value);
  const int rc = q.step();
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  return s.sql_error(rc, op);
}

Error no_such_user(std::string_view op, UserId id) {
  return make_error(ErrorCode::kNotFound, "store: " + std::string(op) + ": no user with id " + std::to_string(id.value));
}

Status require_user(const MeasurementStore::Impl& s, UserId id, std::string_view op) {
  auto exists = user_exists(s, id, op);
  if (!exists) return std::move(exists).error();
  if (!*exists) return no_such_user(op, id);
  return {};
}

// A scan row (columns as kScanSelect in measurement_store.cpp).
Result<Scan> read_scan(const sql::Query& q, std::string_view where) {
  Scan s;
  s.id = ScanId{q.int64(0)};
  s.user = UserId{q.int64(1)};
  s.time_ms = q.int64(2);
  s.sensor_model = q.text(3);
  s.sensor_serial = q.text(4);
  s.software_version = q.text(5);
  s.shape_model_sha256 = q.text(6);
  s.pose_model_sha256 = q.text(7);
  s.frames_total = static_cast<int>(q.int64(8));
  s.frames_fused = static_cast<int>(q.int64(9));
  s.fit_rms_m = q.real_or_nan(10);
  s.fit_inlier_share = q.real_or_nan(11);
  s.trusted = q.int64(12) != 0;
  const std::string outcome = q.text(13);
  const auto parsed = parse_outcome(outcome);
  if (!parsed) {
    return make_error(ErrorCode::kCorrupt, "store: scan " + std::to_string(s.id.value) + " has unknown outcome '" +
                                               outcome + "' (" + std::string(where) + ")");
  }
  s.outcome = *parsed;
  s.reason = q.text(14);
  s.quality_json = q.text(15);
  s.mesh_sha256 = q.opt_text(16).value_or("");
  s.landmarks_sha256 = q.opt_text(17).value_or("");
  if (!q.is_null(18)) {
    Measurements m;
    m.d_eye_m = q.real(19);
    m.morpho_e_m = q.real(20);
    m.morpho_g_m = q.real(21);
    m.annuli_m2 = q.real(22);
    m.ab_m = q.real(23);
    m.morpho_e = q.real(24);
    m.morpho_g = q.real(25);
    m.annuli = q.real(26);
    m.ab = q.real(27);
    m.lambda_nose = q.real(28);
    m.lambda_chin = q.real(29);
    m.ab_lowest_below_chin_m = q.real(30);
    m.geodesic_method = q.text(31);
    s.measurements = std::move(m);
  }
  return s;
}

struct FileToWrite {
  std::string hash;
  const char* ext;
  std::string_view bytes;
};

// Writes the scan's files (content-addressed) and makes them durable. The caller holds
// files.lock shared, so no clean-up removes them before the commit that references them.
Status write_scan_files(const MeasurementStore::Impl& s, const std::vector<FileToWrite>& files) {
  for (const FileToWrite& f : files) {
    if (Status ok = put_content_file(s.files_dir, f.hash, f.ext, f.bytes); !ok) return ok;
  }
  if (!files.empty()) return sync_directory(s.files_dir);
  return {};
}

Status insert_measurements(const MeasurementStore::Impl& s, std::int64_t scan_id, const Measurements& m) {
  sql::Query q(s.st.insert_measurements.get());
  q.bind(1, scan_id)
      .bind(2, m.d_eye_m)
      .bind(3, m.morpho_e_m)
      .bind(4, m.morpho_g_m)
      .bind(5, m.annuli_m2)
      .bind(6, m.ab_m)
      .bind(7, m.morpho_e)
      .bind(8, m.morpho_g)
      .bind(9, m.annuli)
      .bind(10, m.ab)
      .bind(11, m.lambda_nose)
      .bind(12, m.lambda_chin)
      .bind(13, m.ab_lowest_below_chin_m)
      .bind(14, std::string_view(m.geodesic_method));
  const int rc = q.step();
  if (rc != SQLITE_DONE) return s.sql_error(rc, "save_scan: insert measurements");
  return {};
}

// The scan row; kNotFound if the user vanished since the check (a concurrent delete_user).
Result<std::int64_t> insert_scan_row(const MeasurementStore::Impl& s, const NewScan& n, std::string_view mesh_hash,
                                     std::string_view landmarks_hash) {
  sql::Query q(s.st.insert_scan.get());
  q.bind(1, n.user.value)
      .bind(2, n.time_ms)
      .bind(3, std::string_view(n.sensor_model))
      .bind(4, std::string_view(n.sensor_serial))
      .bind(5, std::string_view(n.software_version))
      .bind(6, std::string_view(n.shape_model_sha256))
      .bind(7, std::string_view(n.pose_model_sha256))
      .bind(8, n.frames_total)
      .bind(9, n.frames_fused)
      .bind_finite_or_null(10, n.fit_rms_m)
      .bind_finite_or_null(11, n.fit_inlier_share)
      .bind(12, n.trusted ? 1 : 0)
      .bind(13, std::string_view(outcome_name(n.outcome)))
      .bind(14, std::string_view(n.reason))
      .bind(15, std::string_view(n.quality_json))
      .bind_hash_or_null(16, mesh_hash)
      .bind_hash_or_null(17, landmarks_hash);
  const int rc = q.step();
  if (rc == SQLITE_CONSTRAINT_FOREIGNKEY) return no_such_user("save_scan", n.user);
  if (rc != SQLITE_DONE) return s.sql_error(rc, "save_scan: insert scan");
  return sqlite3_last_insert_rowid(s.db.get());
}

// SQLite's own JSON parser, the one the CHECK on scans.quality_json uses.
Status require_json(const MeasurementStore::Impl& s, std::string_view json) {
  sql::Query q(s.st.json_valid.get());
  q.bind(1, json);
  const int rc = q.step();
  if (rc != SQLITE_ROW) return s.sql_error(rc, "save_scan: check quality_json");
  if (q.int64(0) != 1) return invalid("save_scan", "quality_json is not valid JSON");
  return {};
}

Status call_hook(const MeasurementStore::Impl& s, SaveScanStep step) {
  if (!s.cfg.test_hook) return {};
  return s.cfg.test_hook(step);
}

Result<ScanId> save_scan_impl(const MeasurementStore::Impl& s, const NewScan& n, const std::optional<ScanFiles>& files) {
  if (Status ok = validate_scan(n, files); !ok) return std::move(ok).error();
  // Cheap checks before any file is written: most failures leave nothing behind.
  if (Status ok = require_user(s, n.user, "save_scan"); !ok) return std::move(ok).error();
  if (Status ok = require_json(s, n.quality_json); !ok) return std::move(ok).error();
  std::string mesh_hash, landmarks_hash;
  std::vector<FileToWrite> to_write;
  if (files && !files->mesh_ply.empty()) {
    mesh_hash = sha256_hex(files->mesh_ply);
    to_write.push_back({mesh_hash, "ply", files->mesh_ply});
  }
  if (files && !files->landmarks_json.empty()) {
    landmarks_hash = sha256_hex(files->landmarks_json);
    to_write.push_back({landmarks_hash, "json", files->landmarks_json});
  }

  std::optional<FileLock> lock;
  if (!to_write.empty()) {
    auto l = FileLock::acquire(s.lock_fd.get(), FileLock::Mode::kShared, "files.lock");
    if (!l) return std::move(l).error();
    lock.emplace(std::move(l).value());
    if (Status ok = write_scan_files(s, to_write); !ok) return std::move(ok).error();
  }
  if (Status ok = call_hook(s, SaveScanStep::kFilesWritten); !ok) return std::move(ok).error();

  WriteTransaction tx(s);
  if (Status ok = tx.begin("save_scan: begin"); !ok) return std::move(ok).error();
  auto id = insert_scan_row(s, n, mesh_hash, landmarks_hash);
  if (!id) return std::move(id).error();
  if (n.measurements) {
    if (Status ok = insert_measurements(s, *id, *n.measurements); !ok) return std::move(ok).error();
  }
  if (Status ok = call_hook(s, SaveScanStep::kBeforeCommit); !ok) return std::move(ok).error();
  if (Status ok = tx.commit("save_scan: commit"); !ok) return std::move(ok).error();
  return ScanId{*id};
}

struct ReferenceRule {
  const char* kind;
  double min_si, max_si;
};
constexpr std::array<ReferenceRule, 5> kReferenceRules = {{{"weight", kMinWeightKg, kMaxWeightKg},
                                                          {"waist", kMinWaistHipM, kMaxWaistHipM},
                                                          {"neck", kMinNeckM, kMaxNeckM},
                                                          {"hip", kMinWaistHipM, kMaxWaistHipM},
                                                          {"height", kMinHeightM, kMaxHeightM}}};

// value_si for a valid kind/unit, or the error.
Result<double> reference_value_si(const Reference& r) {
  constexpr std::string_view op = "add_reference";
  const auto rule = std::find_if(kReferenceRules.begin(), kReferenceRules.end(),
                                 [&](const ReferenceRule& x) { return r.kind == x.kind; });
  if (rule == kReferenceRules.end()) {
    return invalid(op, "kind must be weight, waist, neck, hip or height, got \"" + r.kind + "\"");
  }
  double factor = 0;
  if (r.kind == "weight") {
    if (r.unit == "kg") factor = 1;
    if (r.unit == "lb") factor = 0.45359237;  // exact, by definition
  } else {
    if (r.unit == "m") factor = 1;
    if (r.unit == "cm") factor = 0.01;
    if (r.unit == "in") factor = 0.0254;  // exact, by definition
  }
  if (factor == 0) {
    return invalid(op, "unit \"" + r.unit + "\" is not one for " + r.kind +
                           (r.kind == "weight" ? " (kg, lb)" : " (cm, m, in)"));
  }
  const double si = r.value * factor;
  if (!std::isfinite(r.value) || !(si >= rule->min_si && si <= rule->max_si)) {
    return invalid(op, r.kind + " " + std::to_string(r.value) + " " + r.unit + " is outside " +
                           std::to_string(rule->min_si) + ".." + std::to_string(rule->max_si) +
                           (r.kind == "weight" ? " kg" : " m"));
  }
  return si;
}

}  // namespace

const char* outcome_name(ScanOutcome outcome) noexcept {
  const auto i = static_cast<std::size_t>(outcome);
  return i < kOutcomeNames.size() ? kOutcomeNames[i] : "unknown";
}

std::optional<ScanOutcome> parse_outcome(std::string_view name) noexcept {
  for (std::size_t i = 0; i < kOutcomeNames.size(); ++i) {
    if (name == kOutcomeNames[i]) return static_cast<ScanOutcome>(i);
  }
  return std::nullopt;
}

Result<UserId> MeasurementStore::add_user(const NewUser& u) {
  FM_ASSERT(impl_ != nullptr, "use of a moved-from MeasurementStore");
  return guarded("add_user", [&]() -> Result<UserId> {
    if (Status ok = validate_user(u); !ok) return std::move(ok).error();
    const Impl& s = *impl_;
    sql::Query q(s.st.insert_user.get());
    q.bind(1, std::string_view(u.display_name))
        .bind(2, static_cast<std::int64_t>(u.owner_uid))
        .bind(3, now_ms())
        .bind(4, u.sex)
        .bind(5, u.birth_year)
        .bind(6, u.height_m);
    const int rc = q.step();
    if (rc == SQLITE_CONSTRAINT_UNIQUE) return invalid("add_user", "display name '" + u.display_name + "' is taken");
    if (rc != SQLITE_DONE) return s.sql_error(rc, "add_user");
    return UserId{sqlite3_last_insert_rowid(s.db.get())};
  });
}

Result<std::optional<User>> MeasurementStore::get_user(UserId id) const {
  FM_ASSERT(impl_ != nullptr, "use of a moved-from MeasurementStore");
  return guarded("get_user", [&]() -> Result<std::optional<User>> {
    sql::Query q(impl_->st.get_user.get());
    q.bind(1, id.value);
    const int rc = q.step();
    if (rc == SQLITE_DONE) return std::optional<User>();
    if (rc != SQLITE_ROW) return impl_->sql_error(rc, "get_user");
    return std::optional<User>(read_user(q));
  });
}

Result<std::optional<User>> MeasurementStore::find_user(std::string_view display_name) const {
  FM_ASSERT(impl_ != nullptr, "use of a moved-from MeasurementStore");
  return guarded("find_user", [&]() -> Result<std::optional<User>> {
    sql::Query q(impl_->st.find_user.get());
    q.bind(1, display_name);
    const int rc = q.step();
    if (rc == SQLITE_DONE) return std::optional<User>();
    if (rc != SQLITE_ROW) return impl_->sql_error(rc, "find_user");
    return std::optional<User>(read_user(q));
  });
}

Result<std::vector<User>> MeasurementStore::list_users(std::optional<std::uint32_t> owner_uid) const {
  FM_ASSERT(impl_ != nullptr, "use of a moved-from MeasurementStore");
  return guarded("list_users", [&]() -> Result<std::vector<User>> {
    sql::Query q(impl_->st.list_users.get());
    if (owner_uid) q.bind(1, static_cast<std::int64_t>(*owner_uid));
    std::vector<User> out;
    int rc;
    while ((rc = q.step()) == SQLITE_ROW) out.push_back(read_user(q));
    if (rc != SQLITE_DONE) return impl_->sql_error(rc, "list_users");
    return out;
  });
}

Result<bool> MeasurementStore::delete_user(UserId id) {
  FM_ASSERT(impl_ != nullptr, "use of a moved-from MeasurementStore");
  return guarded("delete_user", [&]() -> Result<bool> {
    const Impl& s = *impl_;
    std::set<std::pair<std::string, const char*>> candidates;
    {
      WriteTransaction tx(s);
      if (Status ok = tx.begin("delete_user: begin"); !ok) return std::move(ok).error();
      {
        sql::Query q(s.st.user_files.get());
        q.bind(1, id.value);
        int rc;
        while ((rc = q.step()) == SQLITE_ROW) {
          if (!q.is_null(0)) candidates.emplace(q.text(0), "ply");
          if (!q.is_null(1)) candidates.emplace(q.text(1), "json");
        }
        if (rc != SQLITE_DONE) return s.sql_error(rc, "delete_user: list files");
      }
      {
        sql::Query q(s.st.delete_user.get());
        q.bind(1, id.value);
        const int rc = q.step();
        if (rc != SQLITE_DONE) return s.sql_error(rc, "delete_user");
      }
      if (sqlite3_changes(s.db.get()) == 0) return false;  // rolls back the empty transaction
      if (Status ok = tx.commit("delete_user: commit"); !ok) return std::move(ok).error();
    }
    // The rows are gone; now the files no other scan references. Under the exclusive lock no
    // save_scan is between writing (or reusing) a file and committing its reference.
    auto lock = FileLock::acquire(s.lock_fd.get(), FileLock::Mode::kExclusive, "files.lock");
    if (!lock) return true;  // leftovers are orphans, removed by the next open()
    bool removed = false;
    for (const auto& [hash, ext] : candidates) {
      sql::Query q((std::string_view(ext) == "ply" ? s.st.mesh_referenced : s.st.landmarks_referenced).get());
      q.bind(1, std::string_view(hash));
      const int rc = q.step();
      if (rc != SQLITE_DONE) continue;  // still referenced, or unknown: keep it
      removed |= file_ops().unlink(file_path(hash, ext).c_str()) == 0;
    }
    if (removed) (void)sync_directory(s.files_dir);
    return true;
  });
}

Result<ScanId> MeasurementStore::save_scan(const NewScan& n, const std::optional<ScanFiles>& files) {
  FM_ASSERT(impl_ != nullptr, "use of a moved-from MeasurementStore");
  return guarded("save_scan", [&]() { return save_scan_impl(*impl_, n, files); });
}

Result<std::optional<Scan>> MeasurementStore::get_scan(ScanId id) const {
  FM_ASSERT(impl_ != nullptr, "use of a moved-from MeasurementStore");
  return guarded("get_scan", [&]() -> Result<std::optional<Scan>> {
    sql::Query q(impl_->st.get_scan.get());
    q.bind(1, id.value);
    const int rc = q.step();
    if (rc == SQLITE_DONE) return std::optional<Scan>();
    if (rc != SQLITE_ROW) return impl_->sql_error(rc, "get_scan");
    auto scan = read_scan(q, impl_->where);
    if (!scan) return std::move(scan).error();
    return std::optional<Scan>(std::move(scan).value());
  });
}

Result<std::vector<Scan>> MeasurementStore::list_scans(UserId user, std::int64_t from_ms, std::int64_t to_ms,
                                                       bool only_stored) const {
  FM_ASSERT(impl_ != nullptr, "use of a moved-from MeasurementStore");
  return guarded("list_scans", [&]() -> Result<std::vector<Scan>> {
    if (Status ok = require_user(*impl_, user, "list_scans"); !ok) return std::move(ok).error();
    sql::Query q(impl_->st.list_scans.get());
    q.bind(1, user.value).bind(2, from_ms).bind(3, to_ms).bind(4, only_stored ? 1 : 0);
    std::vector<Scan> out;
    int rc;
    while ((rc = q.step()) == SQLITE_ROW) {
      auto scan = read_scan(q, impl_->where);
      if (!scan) return std::move(scan).error();
      out.push_back(std::move(scan).value());
    }
    if (rc != SQLITE_DONE) return impl_->sql_error(rc, "list_scans");
    return out;
  });
}

Result<std::int64_t> MeasurementStore::add_reference(UserId user, const Reference& r) {
  FM_ASSERT(impl_ != nullptr, "use of a moved-from MeasurementStore");
  return guarded("add_reference", [&]() -> Result<std::int64_t> {
    auto si = reference_value_si(r);
    if (!si) return std::move(si).error();
    const Impl& s = *impl_;
    sql::Query q(s.st.insert_reference.get());
    q.bind(1, user.value)
        .bind(2, r.time_ms)
        .bind(3, std::string_view(r.kind))
        .bind(4, r.value)
        .bind(5, std::string_view(r.unit))
        .bind(6, *si);
    const int rc = q.step();
    if (rc == SQLITE_CONSTRAINT_FOREIGNKEY) return no_such_user("add_reference", user);
    if (rc != SQLITE_DONE) return s.sql_error(rc, "add_reference");
    return sqlite3_last_insert_rowid(s.db.get());
  });
}

Result<std::vector<Reference>> MeasurementStore::list_references(UserId user, std::int64_t from_ms,
                                                                 std::int64_t to_ms) const {
  FM_ASSERT(impl_ != nullptr, "use of a moved-from MeasurementStore");
  return guarded("list_references", [&]() -> Result<std::vector<Reference>> {
    if (Status ok = require_user(*impl_, user, "list_references"); !ok) return std::move(ok).error();
    sql::Query q(impl_->st.list_references.get());
    q.bind(1, user.value).bind(2, from_ms).bind(3, to_ms);
    std::vector<Reference> out;
    int rc;
    while ((rc = q.step()) == SQLITE_ROW) {
      out.push_back(Reference{q.int64(0), q.text(1), q.real(2), q.text(3), q.real(4)});
    }
    if (rc != SQLITE_DONE) return impl_->sql_error(rc, "list_references");
    return out;
  });
}

}  // namespace fm::storage
