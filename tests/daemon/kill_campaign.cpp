// The kill -9 campaign (issue 20, section 1): the real facemorphd on a replayed sensor, several
// clients enrolling users, entering reference values, scanning, deleting users and taking
// backups, and the daemon killed with SIGKILL at random moments (while it captures, while it
// processes, around the store's transaction at the end of a scan, during a backup), then
// restarted. After every kill, with the daemon dead, the state directory is checked against what
// the clients were told:
//   - PRAGMA integrity_check is "ok" and PRAGMA foreign_key_check finds nothing;
//   - every scan row is whole: a stored one has its measurements and both files, whose SHA-256
//     matches their names; any other has neither;
//   - nothing acknowledged is missing: every user, reference value and stored scan a client got an
//     "ok" (or a "scan" event) for is there, every user whose deletion was acknowledged is gone;
//   - every file under backups/ is a whole database (a backup is never left half-written under its
//     final name), every acknowledged backup is there;
// and after the restart, before any request, files/ holds no file that no row references (the
// orphans a kill between the files and the commit leaves are removed by the open).
//
//   fm_kill_campaign [--cycles N] [--seed S] [--keep]
// prints one line per violation and a summary (cycles, kills by phase, orphans seen and removed,
// acknowledged operations checked); exit status 0 only when no violation was seen. The short form
// runs in `make test`; `make kill-campaign` runs the long one (200 cycles).
#include <poll.h>
#include <signal.h>
#include <sys/inotify.h>
#include <sqlite3.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <mutex>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "daemon_harness.h"
#include "storage/sha256.h"

namespace fm::test {
namespace {

using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

Clock::duration seconds(double s) { return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s)); }

// What the clients were told (the campaign's journal); only acknowledged operations are in it.
struct Journal {
  std::map<long long, std::string> users;  // acknowledged user.add, not deleted
  std::set<long long> deleted;             // acknowledged user.delete
  std::set<long long> maybe_deleted;       // user.delete in flight at a kill: either is right
  std::map<long long, long long> references;  // reference id -> user id
  std::map<long long, long long> scans;       // stored scan id (from its "scan" event) -> user id
  std::vector<fs::path> backups;
};

struct Violations {
  int count = 0;
  int cycle = 0;
  void add(const std::string& what) {
    ++count;
    std::printf("VIOLATION (cycle %d): %s\n", cycle, what.c_str());
    std::fflush(stdout);
  }
};

// One read-write connection (it recovers the WAL as the daemon's own open would).
class Db {
 public:
  explicit Db(const fs::path& p) {
    if (sqlite3_open_v2(p.c_str(), &db_, SQLITE_OPEN_READWRITE, nullptr) != SQLITE_OK) {
      sqlite3_close(db_);
      db_ = nullptr;
    }
  }
  ~Db() { sqlite3_close(db_); }
  Db(const Db&) = delete;
  Db& operator=(const Db&) = delete;
  bool ok() const { return db_ != nullptr; }
  // Every row of a query, its columns as text ("" for NULL); nullopt on an SQL error.
  std::optional<std::vector<std::vector<std::string>>> rows(const std::string& sql) const {
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(db_, sql.c_str(), -1, &st, nullptr) != SQLITE_OK) return std::nullopt;
    std::vector<std::vector<std::string>> out;
    int rc;
    while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
      std::vector<std::string> row;
      for (int i = 0; i < sqlite3_column_count(st); ++i) {
        const unsigned char* t = sqlite3_column_text(st, i);
        row.emplace_back(t != nullptr ? reinterpret_cast<const char*>(t) : "");
      }
      out.push_back(std::move(row));
    }
    sqlite3_finalize(st);
    if (rc != SQLITE_DONE) return std::nullopt;
    return out;
  }

 private:
  sqlite3* db_ = nullptr;
};

bool whole_database(const fs::path& p) {
  Db db(p);
  if (!db.ok()) return false;
  auto r = db.rows("PRAGMA integrity_check");
  return r && r->size() == 1 && (*r)[0][0] == "ok";
}

std::set<std::string> referenced_files(const Db& db, Violations& v) {
  std::set<std::string> out;
  auto r = db.rows("SELECT mesh_sha256, landmarks_sha256 FROM scans WHERE outcome = 'stored'");
  if (!r) {
    v.add("the scans table cannot be read");
    return out;
  }
  for (const auto& row : *r) {
    if (!row[0].empty()) out.insert(row[0] + ".ply");
    if (!row[1].empty()) out.insert(row[1] + ".json");
  }
  return out;
}

std::set<std::string> files_in(const fs::path& dir) {
  std::set<std::string> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) out.insert(e.path().filename().string());
  return out;
}

// The checks after a kill, the daemon dead. Returns the number of orphan files seen.
int check_after_kill(const fs::path& state, const Journal& j, Violations& v) {
  Db db(state / "facemorph.db");
  if (!db.ok()) {
    v.add("the database cannot be opened");
    return 0;
  }
  auto ic = db.rows("PRAGMA integrity_check");
  if (!ic || ic->size() != 1 || (*ic)[0][0] != "ok") v.add("integrity_check is not ok");
  auto fk = db.rows("PRAGMA foreign_key_check");
  if (!fk || !fk->empty()) v.add("foreign_key_check found rows");

  // Every scan row whole.
  auto scans = db.rows(
      "SELECT s.id, s.outcome, s.mesh_sha256, s.landmarks_sha256, m.scan_id IS NOT NULL FROM scans s "
      "LEFT JOIN measurements m ON m.scan_id = s.id");
  std::map<long long, std::string> outcome_of;
  if (!scans) {
    v.add("the scans cannot be read");
  } else {
    for (const auto& r : *scans) {
      const long long id = std::stoll(r[0]);
      outcome_of[id] = r[1];
      const bool stored = r[1] == "stored", has_m = r[4] == "1";
      if (stored != has_m) v.add("scan " + r[0] + " (" + r[1] + ") has measurements " + r[4]);
      if (!stored && (!r[2].empty() || !r[3].empty())) v.add("scan " + r[0] + " (" + r[1] + ") references files");
      if (stored) {
        for (const auto& [hash, ext] : {std::pair{r[2], ".ply"}, std::pair{r[3], ".json"}}) {
          const fs::path f = state / "files" / (hash + ext);
          if (hash.empty() || !fs::exists(f)) {
            v.add("stored scan " + r[0] + " misses its " + ext + " file");
          } else if (storage::sha256_hex(file_bytes(f)) != hash) {
            v.add("stored scan " + r[0] + ": " + f.filename().string() + " does not match its hash");
          }
        }
      }
    }
  }
  // Nothing acknowledged missing.
  std::set<long long> users;
  if (auto r = db.rows("SELECT id FROM users")) {
    for (const auto& row : *r) users.insert(std::stoll(row[0]));
  }
  for (const auto& [id, name] : j.users) {
    if (!users.count(id)) v.add("acknowledged user " + std::to_string(id) + " (" + name + ") is missing");
  }
  for (long long id : j.deleted) {
    if (users.count(id)) v.add("user " + std::to_string(id) + " is back after its deletion was acknowledged");
  }
  std::set<long long> refs;
  if (auto r = db.rows("SELECT id FROM reference_values")) {
    for (const auto& row : *r) refs.insert(std::stoll(row[0]));
  }
  for (const auto& [id, user] : j.references) {
    if (!j.deleted.count(user) && !j.maybe_deleted.count(user) && !refs.count(id)) v.add("acknowledged reference " + std::to_string(id) + " is missing");
  }
  for (const auto& [id, user] : j.scans) {
    if (j.deleted.count(user) || j.maybe_deleted.count(user)) continue;
    auto it = outcome_of.find(id);
    if (it == outcome_of.end() || it->second != "stored") v.add("acknowledged stored scan " + std::to_string(id) + " is missing");
  }
  for (const fs::path& b : j.backups) {
    if (!fs::exists(b)) v.add("acknowledged backup " + b.filename().string() + " is missing");
  }
  for (const std::string& name : files_in(state / "backups")) {
    if (name.ends_with(".db") && !whole_database(state / "backups" / name)) v.add("backup " + name + " is not a whole database");
  }
  int orphans = 0;
  const std::set<std::string> used = referenced_files(db, v);
  for (const std::string& name : files_in(state / "files")) {
    if (!used.count(name)) ++orphans;
  }
  return orphans;
}

// Kills `pid` with SIGKILL at a deadline the campaign sets (or never).
class Killer {
 public:
  explicit Killer(pid_t pid) : pid_(pid), thread_([this] { run(); }) {}
  ~Killer() {
    {
      std::lock_guard<std::mutex> l(m_);
      quit_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }
  void at(Clock::time_point t) {
    {
      std::lock_guard<std::mutex> l(m_);
      if (!deadline_) deadline_ = t;
    }
    cv_.notify_all();
  }
  bool armed() const {
    std::lock_guard<std::mutex> l(m_);
    return deadline_.has_value();
  }
  bool fired() const { return fired_; }

 private:
  void run() {
    std::unique_lock<std::mutex> l(m_);
    for (;;) {
      if (quit_) return;
      if (!deadline_) {
        cv_.wait(l);
        continue;
      }
      if (cv_.wait_until(l, *deadline_, [&] { return quit_; })) return;
      ::kill(pid_, SIGKILL);
      fired_ = true;
      return;
    }
  }
  pid_t pid_;
  mutable std::mutex m_;
  std::condition_variable cv_;
  std::optional<Clock::time_point> deadline_;
  bool quit_ = false;
  std::atomic<bool> fired_{false};
  std::thread thread_;
};

bool ok(const json& r) { return r.value("ok", false); }

struct Stats {
  std::map<std::string, int> kills_by_phase, kills_by_mode;
  int orphans_seen = 0, cycles_with_orphans = 0, orphans_left_after_restart = 0;
  int acked_users = 0, acked_deletes = 0, acked_refs = 0, acked_scans = 0, acked_backups = 0, scans_refused = 0;
};

int run(int cycles, unsigned seed, bool keep) {
  if (keep) ::setenv("FM_TEST_KEEP", "1", 1);
  TempDir dir;
  std::printf("kill campaign: %d cycles, seed %u, in %s\n", cycles, seed, dir.path().c_str());
  std::fflush(stdout);
  NotifyListener notify(dir.path() / "notify.sock");
  DaemonOptions o = test_daemon(dir.path(), recordings().person);
  o.settings.push_back(std::string("shape_model=") + FM_SHAPE_MODEL_FILE);
  o.settings.push_back(std::string("pose_model=") + FM_FACE_MODEL_FILE);
  std::mt19937_64 rng(seed);
  auto uniform = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  Journal j;
  Violations v;
  Stats st;
  double scan_s = 0;  // how long a scan takes here, from scan.start's reply to its "scan" event
  int name_counter = 0;

  for (int cycle = 0; cycle <= cycles; ++cycle) {
    v.cycle = cycle;
    Daemon d(o, &notify);
    if (!d.wait_ready(T(60))) {
      v.add("the daemon did not become ready after a kill: " + d.log());
      break;
    }
    // The open removed what a kill between the files and the commit left.
    {
      Db db(o.state_dir / "facemorph.db");
      const std::set<std::string> used = referenced_files(db, v);
      int left = 0;
      for (const std::string& name : files_in(o.state_dir / "files")) left += used.count(name) ? 0 : 1;
      if (left > 0) v.add(std::to_string(left) + " orphan files left after the restart");
      for (const std::string& name : files_in(o.state_dir / "backups")) {
        if (!name.ends_with(".db")) v.add("backups/" + name + " left after the restart");
      }
      st.orphans_left_after_restart += left;
    }
    Client events(o.socket), ops(o.socket), admin(o.socket);
    if (!events.connected() || !ops.connected() || !admin.connected() || !ok(events.call("subscribe"))) {
      v.add("clients cannot connect after a restart");
      break;
    }
    // Cycle 0 only measures a scan (no kill); then each cycle picks when to kill.
    Killer killer(d.pid());
    // kFiles: killed 0-5 ms after save_scan touches files/ (inotify: a new file, or the open of an
    // existing one it reuses: the replayed recording gives the same mesh bytes every time, so after
    // the first scan the content-addressed files already exist), i.e. while the files are written
    // or between them and the commit.
    enum class Mode { kAnytime, kScanEnd, kFiles, kBackup } mode = Mode::kAnytime;
    if (cycle > 0) {
      const double u = uniform(0, 1);
      mode = u < 0.35 ? Mode::kAnytime : u < 0.5 ? Mode::kScanEnd : u < 0.8 ? Mode::kFiles : Mode::kBackup;
    }
    std::atomic<bool> watching{mode == Mode::kFiles};
    const double files_delay_s = uniform(0.0, 0.005);
    std::thread watcher([&] {
      if (!watching) return;
      const int in = ::inotify_init1(IN_CLOEXEC | IN_NONBLOCK);
      if (in < 0 || ::inotify_add_watch(in, (o.state_dir / "files").c_str(), IN_CREATE | IN_MOVED_TO | IN_OPEN) < 0) {
        v.add("inotify on files/ failed");
        return;
      }
      while (watching) {
        pollfd p{in, POLLIN, 0};
        if (::poll(&p, 1, 50) > 0) {
          killer.at(Clock::now() + seconds(files_delay_s));
          break;
        }
      }
      ::close(in);
    });
    struct StopWatching {
      std::atomic<bool>& flag;
      std::thread& t;
      ~StopWatching() {
        flag = false;
        t.join();
      }
    } stop_watching{watching, watcher};
    std::string state = "idle", in_flight;
    auto call = [&](Client& c, const std::string& op, const json& params) {
      in_flight = op;
      json r = c.call(op, params, T(60));
      if (!r.contains("no_reply")) in_flight.clear();  // else it was in flight at the kill
      return r;
    };
    auto live_users = [&] {
      std::vector<long long> ids;
      for (const auto& [id, name] : j.users) ids.push_back(id);
      return ids;
    };
    bool scanning = false, backup_done = false;
    long long scanned_user = 0;
    Clock::time_point scan_started;
    const auto cycle_end = Clock::now() + seconds(T(120));
    while (!killer.fired() && Clock::now() < cycle_end) {
      // Clients at a brisk human pace (a request every ~15 ms), not a flood: a flood of fsynced
      // transactions starves the scan itself (61 s instead of 8 under ASan) and tests nothing more.
      std::this_thread::sleep_for(std::chrono::milliseconds(15));
      // Events: states, and the end of the scan.
      while (auto e = events.event("scan", 0.005)) {
        scanning = false;
        if ((*e)["outcome"] == "stored" && e->contains("scan_id")) {
          j.scans[(*e)["scan_id"].get<long long>()] = scanned_user;
          ++st.acked_scans;
        } else {
          ++st.scans_refused;
        }
        if (cycle == 0) scan_s = std::chrono::duration<double>(Clock::now() - scan_started).count();
      }
      while (auto e = events.event("state", 0.002)) state = (*e).value("state", state);
      if (cycle == 0 && scan_s > 0) break;
      // The state stays small over hundreds of cycles: 3-12 live users, a backup now and then.
      if (j.users.size() < 3 || (j.users.size() < 12 && uniform(0, 1) < 0.15)) {
        char name[48];  // (not std::string's operator+: g++ 12's -Wrestrict false positive)
        std::snprintf(name, sizeof name, "u%u-%d", seed, ++name_counter);
        json r = call(ops, "user.add", {{"name", name}, {"sex", uniform(0, 1) < 0.5 ? "f" : "m"}});
        if (ok(r)) {
          j.users[r["user_id"].get<long long>()] = name;
          ++st.acked_users;
        }
        continue;
      }
      const std::vector<long long> ids = live_users();
      const long long someone = ids[static_cast<std::size_t>(uniform(0, static_cast<double>(ids.size()))) % ids.size()];
      if (!scanning) {
        json r = call(events, "scan.start", {{"user", someone}});
        if (ok(r)) {
          scanning = true;
          scanned_user = someone;
          scan_started = Clock::now();
          if (cycle > 0 && mode == Mode::kAnytime) killer.at(scan_started + seconds(uniform(0.0, 1.3 * scan_s)));
          if (cycle > 0 && mode == Mode::kScanEnd) killer.at(scan_started + seconds(scan_s * uniform(0.95, 1.01)));
        }
        continue;
      }
      const double u = uniform(0, 1);
      if (u < 0.5) {
        json r = call(ops, "reference.add", {{"user", someone}, {"kind", "weight"}, {"value", uniform(50, 110)}, {"unit", "kg"}});
        if (ok(r)) {
          j.references[r["reference_id"].get<long long>()] = someone;
          ++st.acked_refs;
        }
      } else if ((u < 0.65 || ids.size() >= 12) && someone != scanned_user && ids.size() > 3) {
        json r = call(ops, "user.delete", {{"user", someone}});
        if (ok(r)) {
          j.users.erase(someone);
          j.deleted.insert(someone);
          ++st.acked_deletes;
        } else if (r.contains("no_reply")) {
          j.users.erase(someone);
          j.maybe_deleted.insert(someone);
        }
      } else if ((u < 0.68 && !backup_done) || (mode == Mode::kBackup && !backup_done)) {
        if (mode == Mode::kBackup && !killer.armed()) killer.at(Clock::now() + seconds(uniform(0.0, 0.03)));
        json r = call(admin, "backup", json::object());
        backup_done = true;
        if (ok(r)) {
          j.backups.push_back(r["path"].get<std::string>());
          ++st.acked_backups;
        }
      } else {
        (void)call(ops, "history", {{"user", someone}, {"attempts", true}});
      }
    }
    if (cycle == 0) {
      if (scan_s <= 0) {
        v.add("the measuring scan did not finish: " + d.log());
        break;
      }
      std::printf("a scan takes %.2f s here\n", scan_s);
      ::kill(d.pid(), SIGKILL);
    } else if (!killer.fired()) {
      ::kill(d.pid(), SIGKILL);  // the kill point was never reached this cycle (e.g. a scan refused early)
      ++st.kills_by_phase["late (after the cycle's work)"];
    } else {
      ++st.kills_by_phase[in_flight.empty() ? state : state + ", " + in_flight + " in flight"];
      ++st.kills_by_mode[mode == Mode::kAnytime ? "at a random time of the scan" : mode == Mode::kScanEnd ? "around the scan's end"
                         : mode == Mode::kFiles ? "0-5 ms after a scan touched files/" : "0-30 ms into a backup"];
    }
    (void)d.wait_exit(T(10));
    if (std::getenv("FM_DEBUG_COPY")) fs::copy(o.state_dir, dir.path() / ("copy" + std::to_string(cycle)), fs::copy_options::recursive);
    const int orphans = check_after_kill(o.state_dir, j, v);
    // The checked backups are deleted (as an admin would move them away): keeps the disk bounded.
    for (const std::string& name : files_in(o.state_dir / "backups")) fs::remove(o.state_dir / "backups" / name);
    j.backups.clear();
    st.orphans_seen += orphans;
    st.cycles_with_orphans += orphans > 0 ? 1 : 0;
  }

  std::printf("\n%d kill cycles, %d violations\n", cycles, v.count);
  std::printf("kills by phase (the daemon's state as the clients last saw it):\n");
  for (const auto& [phase, n] : st.kills_by_phase) std::printf("  %4d  %s\n", n, phase.c_str());
  std::printf("kills by plan:\n");
  for (const auto& [m, n] : st.kills_by_mode) std::printf("  %4d  %s\n", n, m.c_str());
  std::printf("orphan files after a kill: %d in %d cycles; left after the restart: %d\n", st.orphans_seen,
              st.cycles_with_orphans, st.orphans_left_after_restart);
  std::printf("acknowledged and checked after every later kill: %d users added, %d deleted, %d references, "
              "%d stored scans, %d backups (%d scans not stored: refused, cut short)\n",
              st.acked_users, st.acked_deletes, st.acked_refs, st.acked_scans, st.acked_backups, st.scans_refused);
  return v.count == 0 ? 0 : 1;
}

}  // namespace
}  // namespace fm::test

int main(int argc, char** argv) {
  int cycles = 200;
  unsigned seed = 1;
  bool keep = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--cycles" && i + 1 < argc) {
      cycles = std::atoi(argv[++i]);
    } else if (a == "--seed" && i + 1 < argc) {
      seed = static_cast<unsigned>(std::strtoul(argv[++i], nullptr, 10));
    } else if (a == "--keep") {
      keep = true;
    } else {
      std::fprintf(stderr, "usage: fm_kill_campaign [--cycles N] [--seed S] [--keep]\n");
      return 2;
    }
  }
  if (cycles < 1) {
    std::fprintf(stderr, "fm_kill_campaign: --cycles must be at least 1\n");
    return 2;
  }
  return fm::test::run(cycles, seed, keep);
}
