// Power loss and I/O faults under the store (issue 20, sections 1 and 2), through the crash model
// (tests/storage/crash_vfs.h: SQLite's files through a VFS, the scan files, files.lock and the
// backups' files through the store's file-ops table, one counter for both): a workload of the
// appliance's writes (users, stored and refused scans with their files, reference values, a
// deletion, a backup) is cut at every sync, at every few writes (every write of a scan file) and
// at every directory operation; the unsynced sectors and directory operations are thrown away
// (all of them, or a random half: the disk wrote some), and the store opened again must hold
// everything that was acknowledged, whole (a stored scan's files with their SHA-256), and no
// orphan or temp file. The I/O-fault cases fail one write, sync or directory operation (an I/O
// error, a full disk): the operation fails with kIo and a one-line message, nothing of it remains
// (no row, no temp file), the store goes on working.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <map>
#include <set>
#include <string>

#include "storage/measurement_store.h"
#include "storage/sha256.h"
#include "tests/storage/crash_vfs.h"
#include "tests/storage/store_test_support.h"

namespace fm::storage {
namespace {

namespace fs = std::filesystem;
using test::CrashPlan;
using test::CrashVfs;
using test::Fault;
using test::TempDir;

// What the workload was told.
struct Acks {
  bool opened = false;
  std::map<std::int64_t, std::string> users;  // id -> name, not deleted
  std::set<std::int64_t> deleted;
  std::map<std::int64_t, std::int64_t> scans, refs;  // id -> user
  std::map<std::int64_t, std::pair<std::string, std::string>> stored;  // scans stored with files: mesh, landmarks SHA-256
  std::vector<fs::path> backups;
  std::string first_error;  // the first failure the workload saw
  ErrorCode first_code = ErrorCode::kIo;
  std::vector<std::string> bad;  // what a failed save_scan left behind (checked at once, before any reopen)
};

// After a failed save_scan (the store still open): no row of it, no temp file in files/.
void check_failed_save(const MeasurementStore& s, const fs::path& files_dir, UserId user, std::int64_t time_ms, Acks& a) {
  auto scans = s.list_scans(user, time_ms, time_ms, false);
  if (!scans) {
    a.bad.push_back("list_scans after a failed save: " + scans.error().message);
  } else if (!scans->empty()) {
    a.bad.push_back("a failed save_scan at " + std::to_string(time_ms) + " left its row");
  }
  std::error_code ec;
  for (fs::directory_iterator it(files_dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().native();
    if (name.rfind(".tmp-", 0) == 0) a.bad.push_back("a failed save_scan left the temp file " + name);
  }
}

// The appliance's writes in a few transactions each. Stops at the first failure when `stop_on_error`.
void workload(const fs::path& dir, Acks& a, bool stop_on_error) {
  auto s = MeasurementStore::open(test::config_for(dir));
  if (!s) {
    a.first_error = s.error().message;
    return;
  }
  a.opened = true;
  const auto failed = [&](const Error& e) {
    if (a.first_error.empty()) {
      a.first_error = e.message;
      a.first_code = e.code;
    }
    return stop_on_error;
  };
  for (int i = 0; i < 5; ++i) {
    const std::string name = "user" + std::to_string(i);
    auto u = s->add_user(test::sample_user(name));
    if (!u) {
      if (failed(u.error())) return;
      continue;
    }
    a.users[u->value] = name;
    const ScanFiles files = test::sample_files(i);
    auto scan = s->save_scan(test::sample_stored_scan(*u, 1000 + i, i), files);
    if (!scan) {
      if (failed(scan.error())) return;
      check_failed_save(*s, dir / "files", *u, 1000 + i, a);
    } else {
      a.scans[scan->value] = u->value;
      a.stored[scan->value] = {sha256_hex(files.mesh_ply), sha256_hex(files.landmarks_json)};
    }
    auto refused = s->save_scan(test::sample_attempt(*u, 2000 + i, ScanOutcome::kRefused, "no face"), std::nullopt);
    if (!refused) {
      if (failed(refused.error())) return;
      check_failed_save(*s, dir / "files", *u, 2000 + i, a);
    } else {
      a.scans[refused->value] = u->value;
    }
    auto ref = s->add_reference(*u, Reference{3000 + i, "weight", 70.0 + i, "kg", 0});
    if (!ref) {
      if (failed(ref.error())) return;
    } else {
      a.refs[*ref] = u->value;
    }
    if (i == 3) {
      const std::int64_t victim = a.users.begin()->first;
      auto d = s->delete_user(UserId{victim});
      if (!d) {
        if (failed(d.error())) return;
      } else {
        a.users.erase(victim);
        a.deleted.insert(victim);
      }
    }
    if (i == 2) {
      const fs::path dest = s->backups_dir() / "b.db";
      auto b = s->backup_to(dest);
      if (!b) {
        if (failed(b.error())) return;
      } else {
        a.backups.push_back(dest);
      }
    }
  }
}

// Everything acknowledged is there and whole; returns the violations, one line each.
std::vector<std::string> check(const fs::path& dir, const Acks& a) {
  std::vector<std::string> bad = a.bad;
  OpenReport report;
  auto s = MeasurementStore::open(test::config_for(dir), &report);
  if (!s) {
    if (a.opened) bad.push_back("reopen: " + s.error().message);
    return bad;
  }
  {
    test::RawDb raw(s->database_path(), SQLITE_OPEN_READONLY);
    // After the reopen's clean-up files/ holds exactly the referenced files: no orphan, no temp file.
    std::set<std::string> referenced;
    sqlite3_stmt* q = nullptr;
    if (sqlite3_prepare_v2(raw.get(),
                           "SELECT mesh_sha256 || '.ply' FROM scans WHERE mesh_sha256 IS NOT NULL UNION "
                           "SELECT landmarks_sha256 || '.json' FROM scans WHERE landmarks_sha256 IS NOT NULL",
                           -1, &q, nullptr) == SQLITE_OK) {
      while (sqlite3_step(q) == SQLITE_ROW) referenced.insert(reinterpret_cast<const char*>(sqlite3_column_text(q, 0)));
    }
    sqlite3_finalize(q);
    if (!report.orphans_checked) bad.push_back("the reopen skipped the orphan clean-up");
    for (const std::string& name : test::file_names(dir / "files")) {
      if (referenced.count(name) == 0) bad.push_back("files/" + name + " survived the reopen unreferenced");
    }
    for (const std::string& name : test::file_names(s->backups_dir())) {
      if (name.find(".partial") != std::string::npos) bad.push_back("backups/" + name + " survived the reopen");
    }
    if (raw.text("PRAGMA integrity_check") != "ok") bad.push_back("integrity_check is not ok");
    if (raw.integer("SELECT count(*) FROM scans s LEFT JOIN measurements m ON m.scan_id = s.id "
                    "WHERE (s.outcome = 'stored') <> (m.scan_id IS NOT NULL)") != 0) {
      bad.push_back("a scan row and its measurements disagree");
    }
  }
  for (const auto& [id, name] : a.users) {
    auto u = s->get_user(UserId{id});
    if (!u || !*u || (**u).display_name != name) bad.push_back("acknowledged user " + name + " is missing");
  }
  for (std::int64_t id : a.deleted) {
    auto u = s->get_user(UserId{id});
    if (!u || *u) bad.push_back("deleted user " + std::to_string(id) + " is back");
  }
  for (const auto& [id, user] : a.scans) {
    if (a.deleted.count(user)) continue;
    auto sc = s->get_scan(ScanId{id});
    if (!sc || !*sc) {
      bad.push_back("acknowledged scan " + std::to_string(id) + " is missing");
    } else if (auto it = a.stored.find(id); it != a.stored.end()) {
      const Scan& scan = **sc;
      const auto& [mesh, landmarks] = it->second;
      if (scan.outcome != ScanOutcome::kStored || !scan.measurements || scan.mesh_sha256 != mesh ||
          scan.landmarks_sha256 != landmarks) {
        bad.push_back("acknowledged stored scan " + std::to_string(id) + " is not whole");
        continue;
      }
      for (const auto& [hash, ext] : {std::pair{mesh, "ply"}, std::pair{landmarks, "json"}}) {
        const fs::path p = s->file_path(hash, ext);
        if (!fs::exists(p)) {
          bad.push_back("acknowledged stored scan " + std::to_string(id) + ": its " + ext + " file is lost");
        } else if (sha256_hex(test::read_bytes(p)) != hash) {
          bad.push_back("acknowledged stored scan " + std::to_string(id) + ": its " + ext + " file does not match its SHA-256 (" +
                        std::to_string(fs::file_size(p)) + " bytes)");
        }
      }
    }
  }
  for (const auto& [id, user] : a.refs) {
    if (a.deleted.count(user)) continue;
    auto refs = s->list_references(UserId{user}, 0, 1'000'000);
    bool found = false;
    for (const Reference& r : refs ? *refs : std::vector<Reference>{}) found |= r.time_ms >= 3000;
    if (!found) bad.push_back("acknowledged reference " + std::to_string(id) + " is missing");
  }
  if (auto files = s->verify_files(); !files) bad.push_back("files: " + files.error().message);
  for (const fs::path& b : a.backups) {
    if (!fs::exists(b)) {
      bad.push_back("acknowledged backup " + b.filename().string() + " is missing");
      continue;
    }
    test::RawDb raw(b, SQLITE_OPEN_READONLY);
    if (raw.text("PRAGMA integrity_check") != "ok") bad.push_back("backup " + b.filename().string() + " is not whole");
  }
  return bad;
}

class PowerLoss : public ::testing::Test {
 protected:
  void SetUp() override { CrashVfs::install(); }
  void TearDown() override {
    CrashVfs::plan({});
    CrashVfs::uninstall();
  }
};

// How many writes, syncs and directory operations the workload makes (the crash points to try).
test::CrashCounts workload_calls() {
  TempDir dir;
  CrashVfs::plan({});
  Acks a;
  workload(dir.path(), a, true);
  EXPECT_TRUE(a.first_error.empty()) << a.first_error;
  return CrashVfs::counts();
}

const char* fault_name(Fault f) {
  switch (f) {
    case Fault::kNone: return "none";
    case Fault::kCrashAtWrite: return "crash at write";
    case Fault::kCrashAtSync: return "crash at sync";
    case Fault::kCrashAtDirOp: return "crash at directory operation";
    case Fault::kIoErrorAtWrite: return "EIO at write";
    case Fault::kIoErrorAtSync: return "EIO at sync";
    case Fault::kFullAtWrite: return "ENOSPC at write";
    case Fault::kIoErrorAtDirOp: return "EIO at directory operation";
    case Fault::kFullAtDirOp: return "ENOSPC at directory operation";
  }
  return "?";
}

bool is_file_call(const std::vector<std::int64_t>& file_calls, std::int64_t at) {
  return std::find(file_calls.begin(), file_calls.end(), at) != file_calls.end();
}

TEST_F(PowerLoss, EveryAcknowledgedWriteSurvivesACrashAtAnySyncOrWrite) {
  const test::CrashCounts calls = workload_calls();
  ASSERT_GT(calls.syncs, 10);
  ASSERT_GT(calls.writes, calls.syncs);
  ASSERT_GE(calls.file_syncs.size(), 10u) << "the scan files' fsyncs do not reach the model";
  ASSERT_GE(calls.file_writes.size(), 10u) << "the scan files' writes do not reach the model";
  ASSERT_GE(calls.dir_ops, 10) << "the scan files' renames do not reach the model";
  int runs = 0, crashed = 0, reverted_runs = 0, file_sync_crashes = 0, file_write_crashes = 0, dir_op_crashes = 0;
  test::Reverted reverted;
  const auto run = [&](Fault fault, std::int64_t at, double keep, std::uint64_t seed) {
    TempDir dir;
    CrashVfs::plan({fault, at, keep, seed});
    Acks a;
    workload(dir.path(), a, true);
    ++runs;
    crashed += CrashVfs::counts().crashed ? 1 : 0;
    const test::Reverted n = CrashVfs::revert();  // the store above is closed: the process is gone
    reverted.sectors += n.sectors;
    reverted.file_sectors += n.file_sectors;
    reverted.dir_ops += n.dir_ops;
    reverted_runs += n.sectors + n.dir_ops > 0 ? 1 : 0;
    CrashVfs::plan({});
    for (const std::string& v : check(dir.path(), a)) {
      ADD_FAILURE() << fault_name(fault) << " " << at << " (keep " << keep << "): " << v;
    }
  };
  // At every sync, SQLite's and the files' (temp file, directory, backup): nothing unsynced
  // reaches the disk, or a random half of it does.
  for (std::int64_t at = 1; at <= calls.syncs; ++at) {
    file_sync_crashes += is_file_call(calls.file_syncs, at) ? 1 : 0;
    run(Fault::kCrashAtSync, at, 0.0, 1);
    run(Fault::kCrashAtSync, at, 0.5, static_cast<std::uint64_t>(at));
  }
  // At every 5th write (mid-transaction, mid-checkpoint, mid-backup) and every write of a scan
  // file, a random half kept.
  for (std::int64_t at = 1; at <= calls.writes; ++at) {
    const bool file = is_file_call(calls.file_writes, at);
    if (at % 5 != 1 && !file) continue;
    file_write_crashes += file ? 1 : 0;
    run(Fault::kCrashAtWrite, at, 0.5, static_cast<std::uint64_t>(at));
  }
  // At every create, rename and unlink of the store's files: all, or a random half, of the
  // directory operations not yet fsynced are lost.
  for (std::int64_t at = 1; at <= calls.dir_ops; ++at) {
    ++dir_op_crashes;
    run(Fault::kCrashAtDirOp, at, 0.0, 1);
    run(Fault::kCrashAtDirOp, at, 0.5, static_cast<std::uint64_t>(at));
  }
  EXPECT_EQ(crashed, runs);
  EXPECT_GT(reverted_runs, runs / 2) << "the crashes threw nothing away: the model does not see the writes";
  EXPECT_GT(reverted.file_sectors, 0) << "no scan file write was ever thrown away";
  EXPECT_GT(reverted.dir_ops, 0) << "no directory operation was ever undone";
  std::printf("power loss: %d crashes (%lld syncs of which %zu the files', %lld writes of which %zu the files', "
              "%lld directory operations in the workload; crashes at %d file syncs, %d file writes, %d directory "
              "operations), %lld volatile sectors thrown away (%lld of the store's files), %lld directory operations "
              "undone\n",
              runs, static_cast<long long>(calls.syncs), calls.file_syncs.size(), static_cast<long long>(calls.writes),
              calls.file_writes.size(), static_cast<long long>(calls.dir_ops), file_sync_crashes, file_write_crashes,
              dir_op_crashes, static_cast<long long>(reverted.sectors), static_cast<long long>(reverted.file_sectors),
              static_cast<long long>(reverted.dir_ops));
}

// One write, sync or directory operation fails (EIO, or a full disk on a write or a create): the
// call fails with a one-line kIo error, nothing of it remains (a failed save_scan leaves no row
// and no temp file), the store keeps working (the workload goes on), and what was acknowledged —
// before and after the fault — is there and whole after a reopen, with no orphan file.
TEST_F(PowerLoss, AFailedWriteOrSyncFailsOneOperationCleanlyAndTheStoreGoesOn) {
  const test::CrashCounts calls = workload_calls();
  int faults = 0, failed_ops = 0, file_faults = 0, file_failed_ops = 0;
  const auto run = [&](Fault fault, std::int64_t at, bool file) {
    TempDir dir;
    CrashVfs::plan({fault, at, 0.0, 1});
    Acks a;
    workload(dir.path(), a, false);
    ++faults;
    file_faults += file ? 1 : 0;
    if (!a.first_error.empty()) {
      ++failed_ops;
      file_failed_ops += file ? 1 : 0;
      EXPECT_EQ(a.first_error.find('\n'), std::string::npos) << a.first_error;
      EXPECT_EQ(a.first_error.rfind("store: ", 0), 0u) << a.first_error;
      if (file) {
        EXPECT_EQ(a.first_code, ErrorCode::kIo) << fault_name(fault) << " " << at << ": " << a.first_error;
      }
    }
    CrashVfs::plan({});
    for (const std::string& v : check(dir.path(), a)) ADD_FAILURE() << fault_name(fault) << " " << at << ": " << v;
  };
  // SQLite's and the files' calls alike: every sync, every 7th write.
  for (Fault fault : {Fault::kIoErrorAtSync, Fault::kIoErrorAtWrite, Fault::kFullAtWrite}) {
    const bool sync = fault == Fault::kIoErrorAtSync;
    const std::int64_t n = sync ? calls.syncs : calls.writes;
    const std::int64_t step = sync ? 1 : 7;
    for (std::int64_t at = 1; at <= n; at += step) run(fault, at, is_file_call(sync ? calls.file_syncs : calls.file_writes, at));
  }
  // Every write of a scan file (EIO, ENOSPC) and every create, rename and unlink of the store's.
  for (std::int64_t at : calls.file_writes) {
    if (at % 7 == 1) continue;  // done above
    for (Fault fault : {Fault::kIoErrorAtWrite, Fault::kFullAtWrite}) run(fault, at, true);
  }
  for (std::int64_t at = 1; at <= calls.dir_ops; ++at) {
    for (Fault fault : {Fault::kIoErrorAtDirOp, Fault::kFullAtDirOp}) run(fault, at, true);
  }
  EXPECT_GT(failed_ops, faults / 2) << "most injected faults must reach an operation";
  EXPECT_GT(file_failed_ops, file_faults / 2) << "most faults in the files must reach an operation";
  std::printf("I/O faults: %d injected, %d made an operation fail (in the store's files: %d injected, %d failed)\n",
              faults, failed_ops, file_faults, file_failed_ops);
}

}  // namespace
}  // namespace fm::storage
