// MeasurementStore durability: all-or-nothing scans, a crash between the files and the commit,
// orphan clean-up, two stores in two threads, online backup while another connection writes.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/file.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <thread>

#include "storage/measurement_store.h"
#include "tests/storage/store_test_support.h"

namespace fm::storage {
namespace {

namespace fs = std::filesystem;
using test::TempDir;

std::int64_t count(const fs::path& db, const std::string& sql) {
  test::RawDb raw(db, SQLITE_OPEN_READONLY);
  return raw.integer(sql);
}

// A crash after the files are durable and before the transaction: the hook fails there and
// save_scan stops without clean-up, exactly what a power cut would leave. The next open
// removes the orphans (and leftover temp files) but keeps every referenced file.
TEST(StoreDurability, CrashBetweenFilesAndCommitLeavesOrphansTheNextOpenRemoves) {
  TempDir dir;
  const fs::path files = dir.path() / "files";
  ScanId kept_id;
  std::string kept_mesh;
  {
    StoreConfig cfg = test::config_for(dir.path());
    bool crash = false;
    cfg.test_hook = [&](SaveScanStep step) -> Status {
      if (crash && step == SaveScanStep::kFilesWritten) return make_error(ErrorCode::kIo, "simulated crash");
      return {};
    };
    auto store = test::open_or_fail(cfg);
    ASSERT_TRUE(store);
    auto u = store->add_user(test::sample_user("ana"));
    ASSERT_TRUE(u);
    auto kept = store->save_scan(test::sample_stored_scan(*u, 1), test::sample_files(1));
    ASSERT_TRUE(kept);
    kept_id = *kept;
    kept_mesh = sha256_hex(test::sample_files(1).mesh_ply);
    crash = true;
    auto lost = store->save_scan(test::sample_stored_scan(*u, 2), test::sample_files(2));
    ASSERT_FALSE(lost);
    EXPECT_EQ(lost.error().message, "simulated crash");
    EXPECT_EQ(test::file_names(files).size(), 4u);  // 2 referenced + 2 orphans on disk
    EXPECT_EQ(count(store->database_path(), "SELECT count(*) FROM scans"), 1);
    auto checked = store->verify_files();  // the orphans are not anyone's files
    ASSERT_TRUE(checked);
    EXPECT_EQ(*checked, 2);
  }
  test::write_bytes(files / ".tmp-Ab12Cd", "half a mesh");  // an interrupted temp file
  OpenReport report;
  auto reopened = test::open_or_fail(test::config_for(dir.path()), &report);
  ASSERT_TRUE(reopened);
  EXPECT_TRUE(report.orphans_checked);
  EXPECT_EQ(report.orphans_removed, 3);
  const auto left = test::file_names(files);
  ASSERT_EQ(left.size(), 2u);
  EXPECT_TRUE(std::find(left.begin(), left.end(), kept_mesh + ".ply") != left.end());
  auto checked = reopened->verify_files();
  ASSERT_TRUE(checked) << checked.error().message;
  EXPECT_EQ(*checked, 2);
  auto scan = reopened->get_scan(kept_id);
  ASSERT_TRUE(scan && scan->has_value());
}

TEST(StoreDurability, FailedTransactionLeavesNoRowAndNoReferencedFile) {
  TempDir dir;
  StoreConfig cfg = test::config_for(dir.path());
  bool fail = true;
  cfg.test_hook = [&](SaveScanStep step) -> Status {
    if (fail && step == SaveScanStep::kBeforeCommit) return make_error(ErrorCode::kIo, "injected failure");
    return {};
  };
  auto store = test::open_or_fail(cfg);
  ASSERT_TRUE(store);
  auto u = store->add_user(test::sample_user("ana"));
  ASSERT_TRUE(u);
  auto r = store->save_scan(test::sample_stored_scan(*u, 1), test::sample_files(1));
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().message, "injected failure");
  EXPECT_EQ(count(store->database_path(), "SELECT count(*) FROM scans"), 0);
  EXPECT_EQ(count(store->database_path(), "SELECT count(*) FROM measurements"), 0);
  auto history = store->list_scans(*u, 0, 10, false);
  ASSERT_TRUE(history);
  EXPECT_TRUE(history->empty());
  auto checked = store->verify_files();
  ASSERT_TRUE(checked);
  EXPECT_EQ(*checked, 0);  // written files are orphans: nothing references them

  // The connection is usable afterwards (the transaction was rolled back, not left open).
  fail = false;
  auto ok = store->save_scan(test::sample_stored_scan(*u, 2), test::sample_files(1));
  ASSERT_TRUE(ok) << ok.error().message;
  EXPECT_EQ(count(store->database_path(), "SELECT count(*) FROM scans"), 1);
  EXPECT_TRUE(store->verify_files());
}

// The user disappears between the check and the insert (another connection deletes them while
// this one writes the files): the foreign key refuses the row, kNotFound, nothing stored.
TEST(StoreDurability, UserDeletedConcurrentlyFailsTheForeignKey) {
  TempDir dir;
  auto other = test::open_or_fail(test::config_for(dir.path()));
  ASSERT_TRUE(other);
  auto u = other->add_user(test::sample_user("ana"));
  ASSERT_TRUE(u);
  StoreConfig cfg = test::config_for(dir.path());
  cfg.test_hook = [&](SaveScanStep step) -> Status {
    if (step != SaveScanStep::kFilesWritten) return {};
    auto deleted = other->delete_user(*u);
    if (!deleted) return std::move(deleted).error();
    return {};
  };
  // Without files: with files, save_scan would hold files.lock shared here and delete_user
  // (same thread, in the hook) would wait for it forever. Two threads never deadlock this way.
  auto store = test::open_or_fail(cfg);
  ASSERT_TRUE(store);
  auto r = store->save_scan(test::sample_stored_scan(*u, 1), std::nullopt);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kNotFound) << r.error().message;
  EXPECT_EQ(count(store->database_path(), "SELECT count(*) FROM scans"), 0);
  EXPECT_EQ(count(store->database_path(), "SELECT count(*) FROM measurements"), 0);
}

// Clean-up never takes a file that a save in progress has written but not yet committed: while
// another holder has files.lock, open() skips the orphan scan.
TEST(StoreDurability, OrphanCleanupWaitsForNoSaveInProgress) {
  TempDir dir;
  { ASSERT_TRUE(test::open_or_fail(test::config_for(dir.path()))); }
  test::write_bytes(dir.path() / "files" / (sha256_hex("x") + ".ply"), "x");
  const int fd = ::open((dir.path() / "files.lock").c_str(), O_RDWR | O_CLOEXEC);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(::flock(fd, LOCK_SH), 0);  // as save_scan holds it
  {
    OpenReport report;
    ASSERT_TRUE(test::open_or_fail(test::config_for(dir.path()), &report));
    EXPECT_FALSE(report.orphans_checked);
    EXPECT_EQ(report.orphans_removed, 0);
    EXPECT_EQ(test::file_names(dir.path() / "files").size(), 1u);
  }
  ::close(fd);
  OpenReport report;
  ASSERT_TRUE(test::open_or_fail(test::config_for(dir.path()), &report));
  EXPECT_TRUE(report.orphans_checked);
  EXPECT_EQ(report.orphans_removed, 1);
}

// The daemon opens one store per thread: two stores on one file, writing at once, all succeed
// (WAL + busy timeout + BEGIN IMMEDIATE), including the first open's migrations.
TEST(StoreDurability, TwoStoresInTwoThreads) {
  TempDir dir;
  constexpr int kScansPerThread = 8;
  std::atomic<int> failures{0};
  std::atomic<bool> go{false};
  auto worker = [&](int t) {
    while (!go.load()) std::this_thread::yield();
    auto s = MeasurementStore::open(test::config_for(dir.path()));  // both open a fresh directory
    if (!s) {
      ADD_FAILURE() << "thread " << t << " open: " << s.error().message;
      ++failures;
      return;
    }
    auto u = s->add_user(test::sample_user("user" + std::to_string(t)));
    if (!u) {
      ADD_FAILURE() << "thread " << t << " add_user: " << u.error().message;
      ++failures;
      return;
    }
    for (int i = 0; i < kScansPerThread; ++i) {
      const int k = t * 100 + i;
      auto id = s->save_scan(test::sample_stored_scan(*u, i, k), test::sample_files(k));
      if (!id) {
        ADD_FAILURE() << "thread " << t << " save_scan: " << id.error().message;
        ++failures;
      }
      auto ref = s->add_reference(*u, Reference{i, "weight", 70.0 + i, "kg", 0});
      if (!ref) {
        ADD_FAILURE() << "thread " << t << " add_reference: " << ref.error().message;
        ++failures;
      }
      auto seen = s->list_scans(*u, 0, 1000, true);  // reads interleaved with the other's writes
      if (!seen || static_cast<int>(seen->size()) != i + 1) ++failures;
    }
  };
  std::thread a(worker, 1), b(worker, 2);
  go = true;
  a.join();
  b.join();
  EXPECT_EQ(failures.load(), 0);
  auto store = test::open_or_fail(test::config_for(dir.path()));
  ASSERT_TRUE(store);
  EXPECT_EQ(count(store->database_path(), "SELECT count(*) FROM scans"), 2 * kScansPerThread);
  EXPECT_EQ(count(store->database_path(), "SELECT count(*) FROM reference_values"), 2 * kScansPerThread);
  auto checked = store->verify_files();
  ASSERT_TRUE(checked) << checked.error().message;
  EXPECT_EQ(*checked, 4 * kScansPerThread);
}

// Not a test of its own: the other process of the next test (this binary exec'ed again, so that
// its SQLite starts with no state inherited from the parent, as a fork's would be). Prints the
// number of users, or -1.
TEST(StoreDurabilityChild, CountsUsers) {
  const char* db = std::getenv("FM_STORE_CHILD_DB");
  if (db == nullptr) GTEST_SKIP() << "run by AnotherProcessClosingTheDatabaseKeepsOurCommitsVisible";
  test::RawDb raw(db, SQLITE_OPEN_READWRITE);
  std::printf("users=%lld\n", static_cast<long long>(raw.integer("SELECT count(*) FROM users")));
}

// The daemon's two stores on one file, then another process (an admin's sqlite3, a backup script)
// opens the database and closes it. The second store's open must not have dropped this process's
// POSIX locks (a plain close() of the file does): else that process, seeing no other connection,
// checkpoints and unlinks the WAL, and what this process commits next goes to the unlinked WAL,
// invisible to everyone else and lost at a crash. Found by the kill campaign.
TEST(StoreDurability, AnotherProcessClosingTheDatabaseKeepsOurCommitsVisible) {
  TempDir dir;
  auto main_store = test::open_or_fail(test::config_for(dir.path()));
  ASSERT_TRUE(main_store);
  ASSERT_TRUE(main_store->add_user(test::sample_user("Amy")));
  auto worker_store = test::open_or_fail(test::config_for(dir.path()));
  ASSERT_TRUE(worker_store);
  const fs::path db = main_store->database_path();
  const auto users_seen_by_another_process = [&]() -> long long {
    const std::string cmd = "FM_STORE_CHILD_DB='" + db.string() +
                            "' /proc/" + std::to_string(::getpid()) +
                            "/exe --gtest_filter=StoreDurabilityChild.CountsUsers 2>/dev/null";
    FILE* p = ::popen(cmd.c_str(), "r");
    if (p == nullptr) return -2;
    char line[256];
    long long n = -1;
    while (std::fgets(line, sizeof line, p) != nullptr) std::sscanf(line, "users=%lld", &n);
    ::pclose(p);
    return n;
  };
  EXPECT_EQ(users_seen_by_another_process(), 1);
  EXPECT_TRUE(fs::exists(db.string() + "-wal")) << "the other process deleted the WAL this process writes to";
  ASSERT_TRUE(main_store->add_user(test::sample_user("Zed")));
  EXPECT_EQ(users_seen_by_another_process(), 2) << "a commit of this process is invisible to others";
}

// backup_to while a second connection keeps writing: the copy is a valid, self-contained
// database with the data, and a store opened on it (a restore) sees everything.
TEST(StoreBackup, ConsistentWhileAnotherConnectionWrites) {
  TempDir dir;
  auto store = test::open_or_fail(test::config_for(dir.path()));
  ASSERT_TRUE(store);
  auto u = store->add_user(test::sample_user("ana"));
  ASSERT_TRUE(u);
  ASSERT_TRUE(store->save_scan(test::sample_stored_scan(*u, 1), test::sample_files(1)));
  for (int i = 0; i < 50; ++i) ASSERT_TRUE(store->add_reference(*u, Reference{i, "waist", 80.0 + i * 0.1, "cm", 0}));

  std::atomic<bool> stop{false};
  std::atomic<int> written{0};
  std::atomic<bool> writer_done{false};
  std::thread writer([&] {
    auto w = MeasurementStore::open(test::config_for(dir.path()));
    if (!w) ADD_FAILURE() << w.error().message;
    for (int i = 0; w && i < 2000 && !stop.load(); ++i) {  // bounded either way
      if (!w->add_reference(*u, Reference{1000 + i, "weight", 70, "kg", 0})) break;
      ++written;
    }
    writer_done = true;
  });
  while (written.load() < 5 && !writer_done.load()) std::this_thread::yield();
  std::vector<std::uint64_t> sizes;
  for (int b = 0; b < 3; ++b) {
    const fs::path dest = store->backups_dir() / ("backup" + std::to_string(b) + ".db");
    auto bytes = store->backup_to(dest);
    ASSERT_TRUE(bytes) << bytes.error().message;
    EXPECT_EQ(*bytes, fs::file_size(dest));
    sizes.push_back(*bytes);
  }
  stop = true;
  writer.join();
  EXPECT_GT(written.load(), 0);

  for (int b = 0; b < 3; ++b) {
    const fs::path dest = store->backups_dir() / ("backup" + std::to_string(b) + ".db");
    EXPECT_FALSE(fs::exists(dest.native() + "-wal"));
    test::RawDb raw(dest, SQLITE_OPEN_READONLY);
    EXPECT_EQ(raw.text("PRAGMA quick_check"), "ok");
    EXPECT_EQ(raw.text("PRAGMA journal_mode"), "delete");  // one self-contained file
    EXPECT_EQ(raw.integer("PRAGMA user_version"), latest_schema_version());
    EXPECT_EQ(raw.integer("SELECT count(*) FROM users"), 1);
    EXPECT_EQ(raw.integer("SELECT count(*) FROM scans"), 1);
    EXPECT_GE(raw.integer("SELECT count(*) FROM reference_values"), 50 + 5);
  }

  // Restore: the backup as the database of a new state directory (with the files copied).
  TempDir restored;
  fs::copy(dir.path() / "files", restored.path() / "files", fs::copy_options::recursive);
  fs::copy_file(store->backups_dir() / "backup2.db", restored.path() / "facemorph.db");
  OpenReport report;
  auto back = test::open_or_fail(test::config_for(restored.path()), &report);
  ASSERT_TRUE(back);
  EXPECT_EQ(report.orphans_removed, 0);
  auto history = back->list_scans(*u, 0, 10, true);
  ASSERT_TRUE(history);
  EXPECT_EQ(history->size(), 1u);
  EXPECT_TRUE(back->verify_files());
}

TEST(StoreBackup, RefusesAnExistingDestination) {
  TempDir dir;
  auto store = test::open_or_fail(test::config_for(dir.path()));
  ASSERT_TRUE(store);
  const fs::path dest = dir.path() / "existing.db";
  test::write_bytes(dest, "keep me");
  auto r = store->backup_to(dest);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(test::read_bytes(dest), "keep me");
  // The database itself is no destination either.
  auto self = store->backup_to(store->database_path());
  ASSERT_FALSE(self);
  EXPECT_EQ(self.error().code, ErrorCode::kInvalidArgument);
  // A missing directory is an I/O error, and leaves nothing behind.
  auto nodir = store->backup_to(dir.path() / "no" / "such" / "dir.db");
  ASSERT_FALSE(nodir);
  EXPECT_EQ(nodir.error().code, ErrorCode::kIo);
}

// A backup cut short by a crash (the kill campaign kills during backups): what it wrote is under
// <name>.partial, never under the final name; the next backup of that name and the next open
// remove it.
TEST(StoreBackup, ACopyCutShortIsNeverUnderTheFinalNameAndIsRemoved) {
  TempDir dir;
  fs::path backups;
  {
    auto store = test::open_or_fail(test::config_for(dir.path()));
    ASSERT_TRUE(store);
    backups = store->backups_dir();
    ASSERT_TRUE(store->add_user(test::sample_user("Amy")));
    const fs::path dest = backups / "b1.db";
    test::write_bytes(dest.string() + ".partial", "SQLite format 3");  // a crash mid-copy
    auto bytes = store->backup_to(dest);
    ASSERT_TRUE(bytes) << bytes.error().message;
    EXPECT_FALSE(fs::exists(dest.string() + ".partial"));
    EXPECT_EQ(count(dest, "SELECT count(*) FROM users"), 1);
    test::write_bytes(backups / "b2.db.partial", "half");
    test::write_bytes(backups / "b2.db.partial-journal", "half");
    test::write_bytes(backups / "b3.db.partial-wal", "half");  // the copy is in WAL mode until converted
    test::write_bytes(backups / "b3.db.partial-shm", "half");
    test::write_bytes(backups / "keep.partial.db", "not ours to remove");
  }
  auto reopened = test::open_or_fail(test::config_for(dir.path()));
  ASSERT_TRUE(reopened);
  EXPECT_FALSE(fs::exists(backups / "b2.db.partial"));
  EXPECT_FALSE(fs::exists(backups / "b2.db.partial-journal"));
  EXPECT_FALSE(fs::exists(backups / "b3.db.partial-wal"));
  EXPECT_FALSE(fs::exists(backups / "b3.db.partial-shm"));
  EXPECT_TRUE(fs::exists(backups / "keep.partial.db"));
  EXPECT_TRUE(fs::exists(backups / "b1.db"));
}

}  // namespace
}  // namespace fm::storage
