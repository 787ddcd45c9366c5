// Power loss and I/O faults under the store (issue 20, sections 1 and 2), through the crash VFS
// (tests/storage/crash_vfs.h): a workload of the appliance's writes (users, stored and refused
// scans with their files, reference values, a deletion, a backup) is cut at every sync and at
// every few writes, the unsynced sectors are thrown away (all of them, or a random half: the
// disk wrote some), and the store opened again must hold everything that was acknowledged,
// whole. The I/O-fault cases fail one write or sync (an I/O error, a full disk): the operation
// fails with kIo and a one-line message, nothing of it remains, the store goes on working.
#include <gtest/gtest.h>

#include <cstdio>
#include <map>
#include <set>
#include <string>

#include "storage/measurement_store.h"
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
  std::set<std::int64_t> stored;                     // scans stored with files
  std::vector<fs::path> backups;
  std::string first_error;  // the first failure the workload saw
};

// The appliance's writes in a few transactions each. Stops at the first failure when `stop_on_error`.
void workload(const fs::path& dir, Acks& a, bool stop_on_error) {
  auto s = MeasurementStore::open(test::config_for(dir));
  if (!s) {
    a.first_error = s.error().message;
    return;
  }
  a.opened = true;
  const auto failed = [&](const Error& e) {
    if (a.first_error.empty()) a.first_error = e.message;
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
    auto scan = s->save_scan(test::sample_stored_scan(*u, 1000 + i, i), test::sample_files(i));
    if (!scan) {
      if (failed(scan.error())) return;
    } else {
      a.scans[scan->value] = u->value;
      a.stored.insert(scan->value);
    }
    auto refused = s->save_scan(test::sample_attempt(*u, 2000 + i, ScanOutcome::kRefused, "no face"), std::nullopt);
    if (!refused) {
      if (failed(refused.error())) return;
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
  std::vector<std::string> bad;
  auto s = MeasurementStore::open(test::config_for(dir));
  if (!s) {
    if (a.opened) bad.push_back("reopen: " + s.error().message);
    return bad;
  }
  {
    test::RawDb raw(s->database_path(), SQLITE_OPEN_READONLY);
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
    } else if (a.stored.count(id) && ((**sc).outcome != ScanOutcome::kStored || (**sc).mesh_sha256.empty())) {
      bad.push_back("acknowledged stored scan " + std::to_string(id) + " is not whole");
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

// How many writes and syncs the workload makes (the crash points to try).
test::CrashCounts workload_calls() {
  TempDir dir;
  CrashVfs::plan({});
  Acks a;
  workload(dir.path(), a, true);
  EXPECT_TRUE(a.first_error.empty()) << a.first_error;
  return CrashVfs::counts();
}

TEST_F(PowerLoss, EveryAcknowledgedWriteSurvivesACrashAtAnySyncOrWrite) {
  const test::CrashCounts calls = workload_calls();
  ASSERT_GT(calls.syncs, 10);
  ASSERT_GT(calls.writes, calls.syncs);
  int runs = 0, crashed = 0, reverted_runs = 0;
  std::int64_t reverted_sectors = 0;
  const auto run = [&](Fault fault, std::int64_t at, double keep, std::uint64_t seed) {
    TempDir dir;
    CrashVfs::plan({fault, at, keep, seed});
    Acks a;
    workload(dir.path(), a, true);
    ++runs;
    crashed += CrashVfs::counts().crashed ? 1 : 0;
    const std::int64_t n = CrashVfs::revert();  // the store above is closed: the process is gone
    reverted_sectors += n;
    reverted_runs += n > 0 ? 1 : 0;
    CrashVfs::plan({});
    for (const std::string& v : check(dir.path(), a)) {
      ADD_FAILURE() << (fault == Fault::kCrashAtSync ? "crash at sync " : "crash at write ") << at << " (keep " << keep
                    << "): " << v;
    }
  };
  // At every sync: nothing unsynced reaches the disk, or a random half of it does.
  for (std::int64_t at = 1; at <= calls.syncs; ++at) {
    run(Fault::kCrashAtSync, at, 0.0, 1);
    run(Fault::kCrashAtSync, at, 0.5, static_cast<std::uint64_t>(at));
  }
  // At every 5th write (mid-transaction, mid-checkpoint, mid-backup), a random half kept.
  for (std::int64_t at = 1; at <= calls.writes; at += 5) run(Fault::kCrashAtWrite, at, 0.5, static_cast<std::uint64_t>(at));
  EXPECT_EQ(crashed, runs);
  EXPECT_GT(reverted_runs, runs / 2) << "the crashes threw nothing away: the shim does not see the writes";
  std::printf("power loss: %d crashes (%lld syncs, %lld writes in the workload), %lld volatile sectors thrown away\n",
              runs, static_cast<long long>(calls.syncs), static_cast<long long>(calls.writes),
              static_cast<long long>(reverted_sectors));
}

// One write or sync fails (EIO, or a full disk on a write): the call fails with a one-line kIo
// error, the store keeps working (the workload goes on), and what was acknowledged — before and
// after the fault — is there and whole after a reopen.
TEST_F(PowerLoss, AFailedWriteOrSyncFailsOneOperationCleanlyAndTheStoreGoesOn) {
  const test::CrashCounts calls = workload_calls();
  int faults = 0, failed_ops = 0;
  for (Fault fault : {Fault::kIoErrorAtSync, Fault::kIoErrorAtWrite, Fault::kFullAtWrite}) {
    const std::int64_t n = fault == Fault::kIoErrorAtSync ? calls.syncs : calls.writes;
    const std::int64_t step = fault == Fault::kIoErrorAtSync ? 1 : 7;
    for (std::int64_t at = 1; at <= n; at += step) {
      TempDir dir;
      CrashVfs::plan({fault, at, 0.0, 1});
      Acks a;
      workload(dir.path(), a, false);
      ++faults;
      if (!a.first_error.empty()) {
        ++failed_ops;
        EXPECT_EQ(a.first_error.find('\n'), std::string::npos) << a.first_error;
        EXPECT_EQ(a.first_error.rfind("store: ", 0), 0u) << a.first_error;
      }
      CrashVfs::plan({});
      for (const std::string& v : check(dir.path(), a)) ADD_FAILURE() << "fault at call " << at << ": " << v;
    }
  }
  EXPECT_GT(failed_ops, faults / 2) << "most injected faults must reach an operation";
  std::printf("I/O faults: %d injected, %d made an operation fail\n", faults, failed_ops);
}

}  // namespace
}  // namespace fm::storage
