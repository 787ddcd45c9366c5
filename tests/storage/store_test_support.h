// Shared fixtures of the fm_test_store suite: temp state directories with real database files,
// sample users / scans / files, and raw SQLite access for building and inspecting databases.
#pragma once

#include <gtest/gtest.h>
#include <sqlite3.h>
#include <stdlib.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <optional>
#include <string>
#include <system_error>
#include <vector>

#include "storage/measurement_store.h"
#include "tests/support/temp_dir.h"

namespace fm::storage::test {

namespace fs = std::filesystem;

using fm::test::TempDir;  // tests/support/temp_dir.h

inline StoreConfig config_for(const fs::path& state_dir) {
  StoreConfig cfg;
  cfg.state_dir = state_dir;
  cfg.busy_timeout_ms = 10'000;  // qemu + ASan on a loaded 2-core machine
  return cfg;
}

inline std::string read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

inline void write_bytes(const fs::path& p, const std::string& bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << bytes;
}

// The regular files in `dir`, by name.
inline std::vector<std::string> file_names(const fs::path& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) out.push_back(e.path().filename().string());
  std::sort(out.begin(), out.end());
  return out;
}

inline NewUser sample_user(std::string name, std::uint32_t owner = 1000) {
  NewUser u;
  u.display_name = std::move(name);
  u.owner_uid = owner;
  return u;
}

// Distinct, awkward doubles (not exactly representable in decimal) per `k`.
inline Measurements sample_measurements(int k) {
  const double f = 1.0 + k / 7.0;
  Measurements m;
  m.d_eye_m = 0.0631 * f;
  m.morpho_e_m = 0.1234567890123 * f;
  m.morpho_g_m = 0.1411111111111 * f;
  m.annuli_m2 = 0.00912345678 * f;
  m.ab_m = 0.2212121212121 * f;
  m.morpho_e = m.morpho_e_m / m.d_eye_m;
  m.morpho_g = m.morpho_g_m / m.d_eye_m;
  m.annuli = m.annuli_m2 / (m.d_eye_m * m.d_eye_m);
  m.ab = m.ab_m / m.d_eye_m;
  m.lambda_nose = 0.3;
  m.lambda_chin = 0.7 + k * 1e-3;
  m.ab_lowest_below_chin_m = -0.004 + k * 1e-3;
  m.geodesic_method = k % 2 == 0 ? "exact" : "dijkstra";
  return m;
}

inline NewScan sample_stored_scan(UserId user, std::int64_t time_ms, int k = 0) {
  NewScan s;
  s.user = user;
  s.time_ms = time_ms;
  s.sensor_model = "kinect1";
  s.sensor_serial = "A00362A01234567B";
  s.software_version = "0.1.0-test";
  s.shape_model_sha256 = sha256_hex("shape model");
  s.pose_model_sha256 = sha256_hex("pose model");
  s.frames_total = 150;
  s.frames_fused = 131 - k % 100;
  s.fit_rms_m = 0.00123 + k * 1e-5;
  s.fit_inlier_share = 0.934;
  s.trusted = true;
  s.outcome = ScanOutcome::kStored;
  s.reason = "";
  s.quality_json = R"({"frames":{"fused":131},"fit":{"rms_m":0.00123},"note":"k=)" + std::to_string(k) + "\"}";
  s.measurements = sample_measurements(k);
  return s;
}

inline NewScan sample_attempt(UserId user, std::int64_t time_ms, ScanOutcome outcome, std::string reason) {
  NewScan s;
  s.user = user;
  s.time_ms = time_ms;
  s.sensor_model = "replay";
  s.sensor_serial = "/var/lib/facemorph/recordings/week1";
  s.software_version = "0.1.0-test";
  s.frames_total = 40;
  s.frames_fused = 0;
  s.outcome = outcome;
  s.reason = std::move(reason);
  s.quality_json = R"({"frames":{"fused":0}})";
  return s;
}

inline ScanFiles sample_files(int k) {
  ScanFiles f;
  f.mesh_ply = "ply\nformat ascii 1.0\ncomment mesh " + std::to_string(k) + "\nelement vertex 0\nend_header\n";
  f.landmarks_json = R"({"landmarks":)" + std::to_string(k) + "}";
  return f;
}

// Raw SQLite access (tests only): open, exec, read one integer.
class RawDb {
 public:
  explicit RawDb(const fs::path& p, int flags = SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE) {
    if (sqlite3_open_v2(p.c_str(), &db_, flags, nullptr) != SQLITE_OK) ADD_FAILURE() << "open " << p;
  }
  ~RawDb() { sqlite3_close_v2(db_); }
  RawDb(const RawDb&) = delete;
  RawDb& operator=(const RawDb&) = delete;
  sqlite3* get() const { return db_; }
  void exec(const std::string& sql) {
    char* err = nullptr;
    if (sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &err) != SQLITE_OK) {
      ADD_FAILURE() << "exec: " << (err != nullptr ? err : "?") << "\n" << sql;
    }
    sqlite3_free(err);
  }
  std::int64_t integer(const std::string& sql) {
    sqlite3_stmt* s = nullptr;
    std::int64_t v = -1;
    if (sqlite3_prepare_v2(db_, sql.c_str(), -1, &s, nullptr) == SQLITE_OK && sqlite3_step(s) == SQLITE_ROW) {
      v = sqlite3_column_int64(s, 0);
    } else {
      ADD_FAILURE() << "query: " << sqlite3_errmsg(db_) << "\n" << sql;
    }
    sqlite3_finalize(s);
    return v;
  }
  std::string text(const std::string& sql) {
    sqlite3_stmt* s = nullptr;
    std::string v;
    if (sqlite3_prepare_v2(db_, sql.c_str(), -1, &s, nullptr) == SQLITE_OK && sqlite3_step(s) == SQLITE_ROW) {
      const auto* p = sqlite3_column_text(s, 0);
      if (p != nullptr) v = reinterpret_cast<const char*>(p);
    } else {
      ADD_FAILURE() << "query: " << sqlite3_errmsg(db_) << "\n" << sql;
    }
    sqlite3_finalize(s);
    return v;
  }

 private:
  sqlite3* db_ = nullptr;
};

// Opens a store or fails the test (use inside ASSERT_NO_FATAL_FAILURE or check has_value).
inline std::optional<MeasurementStore> open_or_fail(const StoreConfig& cfg, OpenReport* report = nullptr) {
  auto s = MeasurementStore::open(cfg, report);
  if (!s) {
    ADD_FAILURE() << "open: " << s.error().message;
    return std::nullopt;
  }
  return std::move(s).value();
}

}  // namespace fm::storage::test
