// MeasurementStore::open: a fresh state directory, corrupt and foreign files (never touched),
// a newer schema (never downgraded), migrations from every earlier schema version.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <thread>

#include "storage/measurement_store.h"
#include "storage/migrations.h"
#include "tests/storage/store_test_support.h"

namespace fm::storage {
namespace {

namespace fs = std::filesystem;
using test::TempDir;

fs::path db_of(const TempDir& d) { return d.path() / "facemorph.db"; }

// The schema as SQLite keeps it, for comparing a migrated database with a fresh one.
std::string schema_of(const fs::path& db) {
  test::RawDb raw(db, SQLITE_OPEN_READONLY);
  return raw.text("SELECT group_concat(type || ' ' || name || ': ' || ifnull(sql, ''), char(10)) FROM "
                  "(SELECT * FROM sqlite_schema ORDER BY type, name)");
}

// A database with some data in it, closed (so the WAL is checkpointed into the file);
// `references` more rows are added in one raw transaction (one fsync, not one per row).
void make_populated(const TempDir& d, int references = 0) {
  UserId u;
  {
    auto store = test::open_or_fail(test::config_for(d.path()));
    ASSERT_TRUE(store);
    auto id = store->add_user(test::sample_user("ana"));
    ASSERT_TRUE(id);
    u = *id;
    ASSERT_TRUE(store->save_scan(test::sample_stored_scan(u, 1), test::sample_files(1)));
  }
  if (references > 0) {
    test::RawDb raw(db_of(d));
    std::string sql = "BEGIN;";
    for (int i = 0; i < references; ++i) {
      sql += "INSERT INTO reference_values (user_id, time_ms, kind, value, unit, value_si) VALUES (" +
             std::to_string(u.value) + ", " + std::to_string(i) + ", 'weight', 60, 'kg', 60);";
    }
    raw.exec(sql + "COMMIT;");
  }
}

void expect_refused(const TempDir& d, ErrorCode code, const char* what, const char* says = "") {
  const std::string before = test::read_bytes(db_of(d));
  auto s = MeasurementStore::open(test::config_for(d.path()));
  ASSERT_FALSE(s) << what;
  EXPECT_EQ(s.error().code, code) << what << ": " << s.error().message;
  EXPECT_NE(s.error().message.find(db_of(d).string()), std::string::npos) << s.error().message;
  EXPECT_EQ(s.error().message.find('\n'), std::string::npos);
  EXPECT_NE(s.error().message.find(says), std::string::npos) << s.error().message;
  EXPECT_TRUE(test::read_bytes(db_of(d)) == before) << what << ": the file was modified";
  // And again: a refused file stays refused (nothing was "repaired" or recreated).
  auto again = MeasurementStore::open(test::config_for(d.path()));
  ASSERT_FALSE(again);
  EXPECT_EQ(again.error().code, code);
  EXPECT_TRUE(test::read_bytes(db_of(d)) == before) << what << ": the file was modified";
}

TEST(StoreOpen, FreshStateDirectory) {
  TempDir d;
  const fs::path state = d.path() / "var" / "lib" / "facemorph";
  OpenReport report;
  auto s = test::open_or_fail(test::config_for(state), &report);
  ASSERT_TRUE(s);
  EXPECT_EQ(report.schema_version_before, 0);
  EXPECT_EQ(report.schema_version, latest_schema_version());
  EXPECT_EQ(s->schema_version(), latest_schema_version());
  EXPECT_TRUE(report.orphans_checked);
  EXPECT_TRUE(fs::is_directory(state / "files"));
  EXPECT_TRUE(fs::is_directory(state / "backups"));
  EXPECT_EQ(s->database_path(), state / "facemorph.db");
  EXPECT_EQ(s->backups_dir(), state / "backups");
  test::RawDb raw(state / "facemorph.db", SQLITE_OPEN_READONLY);
  EXPECT_EQ(raw.text("PRAGMA journal_mode"), "wal");  // persistent in the file
  EXPECT_EQ(raw.integer("PRAGMA user_version"), latest_schema_version());
}

TEST(StoreOpen, ReopenKeepsData) {
  TempDir d;
  make_populated(d, 3);
  OpenReport report;
  auto s = test::open_or_fail(test::config_for(d.path()), &report);
  ASSERT_TRUE(s);
  EXPECT_EQ(report.schema_version_before, latest_schema_version());
  EXPECT_EQ(report.orphans_removed, 0);
  auto u = s->find_user("ana");
  ASSERT_TRUE(u && u->has_value());
  auto refs = s->list_references((*u)->id, 0, 10);
  ASSERT_TRUE(refs);
  EXPECT_EQ(refs->size(), 3u);
  EXPECT_TRUE(s->verify_files());
}

TEST(StoreOpen, BadConfig) {
  auto empty = MeasurementStore::open(StoreConfig{});
  ASSERT_FALSE(empty);
  EXPECT_EQ(empty.error().code, ErrorCode::kInvalidArgument);
  TempDir d;
  test::write_bytes(d.path() / "a_file", "x");
  auto file = MeasurementStore::open(test::config_for(d.path() / "a_file"));
  ASSERT_FALSE(file);
  EXPECT_EQ(file.error().code, ErrorCode::kIo);
  StoreConfig negative = test::config_for(d.path());
  negative.busy_timeout_ms = -1;
  EXPECT_FALSE(MeasurementStore::open(negative));
}

// ------------------------------------------------------------------------------------------
// Corrupt, foreign and newer files: refused, byte for byte untouched.

TEST(StoreOpen, CorruptMagicIsRefusedAndKept) {
  TempDir d;
  make_populated(d);
  ASSERT_FALSE(fs::exists(db_of(d).native() + "-wal"));  // all data is in the main file
  std::string bytes = test::read_bytes(db_of(d));
  for (int i = 0; i < 16; ++i) bytes[static_cast<std::size_t>(i)] = 'X';
  test::write_bytes(db_of(d), bytes);
  expect_refused(d, ErrorCode::kCorrupt, "magic overwritten", "not an SQLite database");
}

TEST(StoreOpen, CorruptHeaderFieldsAreRefusedAndKept) {
  TempDir d;
  make_populated(d);
  std::string bytes = test::read_bytes(db_of(d));
  for (std::size_t i = 16; i < 100; ++i) bytes[i] = static_cast<char>(0xff);  // page size, counts, ...
  test::write_bytes(db_of(d), bytes);
  expect_refused(d, ErrorCode::kCorrupt, "header fields overwritten");
}

TEST(StoreOpen, CorruptPageInTheMiddleIsRefusedAndKept) {
  TempDir d;
  make_populated(d, 600);  // enough rows for a few dozen b-tree pages
  std::string bytes = test::read_bytes(db_of(d));
  test::RawDb probe(db_of(d), SQLITE_OPEN_READONLY);
  const auto page_size = static_cast<std::size_t>(probe.integer("PRAGMA page_size"));
  const std::size_t pages = bytes.size() / page_size;
  ASSERT_GE(pages, 8u);
  EXPECT_EQ(probe.integer("PRAGMA freelist_count"), 0);  // every page is in use
  const std::size_t victim = pages / 2;
  for (std::size_t i = 0; i < page_size; ++i) bytes[victim * page_size + i] = static_cast<char>(0x5a);
  test::write_bytes(db_of(d), bytes);
  expect_refused(d, ErrorCode::kCorrupt, "page in the middle overwritten", "quick_check: ");
}

TEST(StoreOpen, NonSqliteFilesAreRefusedAndKept) {
  TempDir d;
  test::write_bytes(db_of(d), "this is not a database, but the user's thesis. keep it.\n");
  expect_refused(d, ErrorCode::kCorrupt, "text file");
  std::string long_text;
  for (int i = 0; i < 200; ++i) long_text += "a line of a text file that happens to be long enough\n";
  test::write_bytes(db_of(d), long_text);
  expect_refused(d, ErrorCode::kCorrupt, "long text file");
  test::write_bytes(db_of(d), "SQL");
  expect_refused(d, ErrorCode::kCorrupt, "three bytes");
}

TEST(StoreOpen, NewerSchemaVersionIsRefusedAndKept) {
  TempDir d;
  make_populated(d);
  {
    test::RawDb raw(db_of(d));
    raw.exec("PRAGMA user_version = " + std::to_string(latest_schema_version() + 1));
  }
  expect_refused(d, ErrorCode::kUnsupported, "newer user_version", "newer");
}

// ------------------------------------------------------------------------------------------
// Migrations: a database at every earlier version, with data, opens with the data intact.

// Applies migrations 1..version with raw SQLite, as an older facemorph would have.
void build_at_version(const fs::path& db, int version) {
  test::RawDb raw(db);
  raw.exec("PRAGMA journal_mode=WAL");
  for (const Migration& m : migrations()) {
    if (m.version > version) break;
    raw.exec(std::string("BEGIN; ") + m.sql + "; PRAGMA user_version = " + std::to_string(m.version) + "; COMMIT;");
  }
}

// Data as each version's schema allows, inserted with that version's columns.
void seed_at_version(const fs::path& db, int version) {
  test::RawDb raw(db);
  if (version >= 1) {
    const std::string mesh = sha256_hex("old mesh");
    raw.exec("INSERT INTO users (id, display_name, owner_uid, created_ms, sex, birth_year, height_m) "
             "VALUES (7, 'old user', 1000, 1600000000000, 'm', 1970, 1.8);"
             "INSERT INTO scans (id, user_id, time_ms, sensor_model, sensor_serial, software_version, "
             "shape_model_sha256, pose_model_sha256, frames_total, frames_fused, fit_rms_m, fit_inlier_share, "
             "trusted, outcome, reason, quality_json, mesh_sha256, landmarks_sha256) VALUES "
             "(3, 7, 1600000001000, 'kinect1', 'S1', '0.0.9', '', '', 150, 120, 0.0011, 0.95, 1, 'stored', '', "
             "'{\"old\":true}', '" + mesh + "', NULL),"
             "(4, 7, 1600000002000, 'kinect1', 'S1', '0.0.9', '', '', 30, 0, NULL, NULL, 0, 'timeout', 'no head', "
             "'{}', NULL, NULL);"
             "INSERT INTO measurements VALUES (3, 0.063, 0.12, 0.14, 0.009, 0.22, 1.9, 2.2, 2.3, 3.5, 0.3, 0.7, "
             "-0.004, 'exact');");
    test::write_bytes(db.parent_path() / "files" / (mesh + ".ply"), "old mesh");
  }
  if (version >= 2) {
    raw.exec("INSERT INTO reference_values (user_id, time_ms, kind, value, unit, value_si) "
             "VALUES (7, 1600000000500, 'weight', 176.0, 'lb', 79.83225712);");
  }
}

void check_seed(MeasurementStore& s, int version) {
  if (version < 1) {
    auto users = s.list_users();
    ASSERT_TRUE(users);
    EXPECT_TRUE(users->empty());
    return;
  }
  auto u = s.get_user(UserId{7});
  ASSERT_TRUE(u && u->has_value());
  EXPECT_EQ((*u)->display_name, "old user");
  EXPECT_EQ((*u)->height_m, 1.8);
  auto all = s.list_scans(UserId{7}, 0, std::numeric_limits<std::int64_t>::max(), false);
  ASSERT_TRUE(all) << all.error().message;
  ASSERT_EQ(all->size(), 2u);
  EXPECT_EQ((*all)[0].id, ScanId{3});
  ASSERT_TRUE((*all)[0].measurements);
  EXPECT_EQ((*all)[0].measurements->ab, 3.5);
  EXPECT_EQ((*all)[0].mesh_sha256, sha256_hex("old mesh"));
  EXPECT_EQ((*all)[1].outcome, ScanOutcome::kTimeout);
  EXPECT_TRUE(std::isnan((*all)[1].fit_rms_m));
  auto files = s.verify_files();
  ASSERT_TRUE(files) << files.error().message;  // the referenced file survived the clean-up
  EXPECT_EQ(*files, 1);
  auto refs = s.list_references(UserId{7}, 0, std::numeric_limits<std::int64_t>::max());
  ASSERT_TRUE(refs) << refs.error().message;
  EXPECT_EQ(refs->size(), version >= 2 ? 1u : 0u);
  // New writes work on the migrated database, and new ids continue after the old ones.
  auto ref = s.add_reference(UserId{7}, Reference{1, "waist", 90, "cm", 0});
  EXPECT_TRUE(ref) << ref.error().message;
  auto scan = s.save_scan(test::sample_stored_scan(UserId{7}, 1700000000000), test::sample_files(9));
  ASSERT_TRUE(scan) << scan.error().message;
  EXPECT_GT(scan->value, 4);
}

TEST(StoreMigrations, VersionsAreNumberedFromOne) {
  int expected = 1;
  for (const Migration& m : migrations()) EXPECT_EQ(m.version, expected++);
  EXPECT_EQ(latest_schema_version(), expected - 1);
  EXPECT_GE(latest_schema_version(), 2);
}

TEST(StoreMigrations, FromEveryEarlierVersionWithData) {
  TempDir fresh;
  { ASSERT_TRUE(test::open_or_fail(test::config_for(fresh.path()))); }
  const std::string fresh_schema = schema_of(db_of(fresh));

  for (int v = 0; v < latest_schema_version(); ++v) {
    SCOPED_TRACE("from schema version " + std::to_string(v));
    TempDir d;
    fs::create_directories(d.path() / "files");
    build_at_version(db_of(d), v);
    seed_at_version(db_of(d), v);
    OpenReport report;
    auto s = test::open_or_fail(test::config_for(d.path()), &report);
    ASSERT_TRUE(s);
    EXPECT_EQ(report.schema_version_before, v);
    EXPECT_EQ(report.schema_version, latest_schema_version());
    EXPECT_EQ(report.orphans_removed, 0);
    check_seed(*s, v);
    EXPECT_EQ(schema_of(db_of(d)), fresh_schema);  // migrated == created fresh
  }
}

// Version 0 as an empty file (what `touch facemorph.db` leaves) and as an SQLite database
// without tables.
TEST(StoreMigrations, FromAnEmptyFile) {
  TempDir d;
  test::write_bytes(db_of(d), "");
  OpenReport report;
  auto s = test::open_or_fail(test::config_for(d.path()), &report);
  ASSERT_TRUE(s);
  EXPECT_EQ(report.schema_version_before, 0);
  EXPECT_EQ(report.schema_version, latest_schema_version());
  EXPECT_TRUE(s->add_user(test::sample_user("ana")));
}

TEST(StoreMigrations, FromAnEmptySqliteDatabase) {
  TempDir d;
  {
    test::RawDb raw(db_of(d));
    raw.exec("PRAGMA page_size = 1024; VACUUM;");  // writes the header: a real, table-less database
  }
  ASSERT_GT(fs::file_size(db_of(d)), 0u);
  OpenReport report;
  auto s = test::open_or_fail(test::config_for(d.path()), &report);
  ASSERT_TRUE(s);
  EXPECT_EQ(report.schema_version_before, 0);
  EXPECT_TRUE(s->add_user(test::sample_user("ana")));
}

// Two threads open the same fresh directory at once: each migration step is applied once.
TEST(StoreMigrations, ConcurrentFirstOpens) {
  for (int round = 0; round < 8; ++round) {
    SCOPED_TRACE("round " + std::to_string(round));
    TempDir d;
    Status results[2];
    std::thread a([&] {
      auto s = MeasurementStore::open(test::config_for(d.path()));
      if (!s) results[0] = s.error();
    });
    std::thread b([&] {
      auto s = MeasurementStore::open(test::config_for(d.path()));
      if (!s) results[1] = s.error();
    });
    a.join();
    b.join();
    EXPECT_TRUE(results[0]) << results[0].error().message;
    EXPECT_TRUE(results[1]) << results[1].error().message;
    test::RawDb raw(db_of(d), SQLITE_OPEN_READONLY);
    EXPECT_EQ(raw.integer("PRAGMA user_version"), latest_schema_version());
  }
}

}  // namespace
}  // namespace fm::storage
