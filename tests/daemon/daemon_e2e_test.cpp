// facemorphd end to end (issue 15; STYLE G20): the real daemon binary on replayed recordings, a
// real socket, a real NOTIFY_SOCKET listener and real SQLite files. The scan the daemon stores
// must equal what the shared pipeline gives in-process on the same recording.
#include <grp.h>
#include <signal.h>
#include <sched.h>
#include <sys/ptrace.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>

#include "daemon_harness.h"
#include "drivers/depth/fakenect_recording.h"
#include "drivers/depth/freenect_source.h"
#include "drivers/depth/openni2_source.h"
#include "drivers/leds/led_table.h"
#include "scan/model_files.h"
#include "scan/scan_json.h"
#include "scan/scan_session.h"
#include "storage/files/atomic_write.h"
#include "storage/measurement_store.h"
#include "tests/support/oni_recording.h"
#include "tools/head_options.h"
#include "tools/pipeline_steps.h"

namespace fm::test {
namespace {

using json = nlohmann::json;


// The scan of a recording as `facemorph scan` takes it: the shared pipeline in-process.
nlohmann::ordered_json in_process_scan(const fs::path& recording) {
  auto shape = scan::load_shape_model(FM_SHAPE_MODEL_FILE);
  auto face = scan::load_face_model(FM_FACE_MODEL_FILE);
  auto src = ReplaySource::open(recording);
  if (!shape || !face || !src) return {};
  scan::ScanConfig cfg;
  cfg.intrinsics = (*src)->info().intrinsics;
  cfg.max_frames = 300;
  scan::ScanSession s(cfg, scan::ScanModels{&shape->model, &face->model});
  s.start();
  std::vector<std::uint16_t> raw(static_cast<std::size_t>(cfg.intrinsics.width * cfg.intrinsics.height));
  for (;;) {
    auto meta = (*src)->read(raw);
    if (!meta || !*meta) break;
    (void)s.push(raw, (**meta).time_s);
  }
  if (!s.build_surface()) return {};
  const scan::ScanVerdict v = s.label_and_measure();
  return scan::verdict_to_json(s.frame_summary(), v, cfg.measure);
}

DaemonOptions with_models(DaemonOptions o) {
  o.settings.push_back(std::string("shape_model=") + FM_SHAPE_MODEL_FILE);
  o.settings.push_back(std::string("pose_model=") + FM_FACE_MODEL_FILE);
  return o;
}

TEST(Daemon, ScansStoresAndAnswersHistoryAcrossARestart) {
  TempDir dir;
  NotifyListener notify(dir.path() / "notify.sock");
  DaemonOptions o = with_models(test_daemon(dir.path(), recordings().root));
  auto d = std::make_unique<Daemon>(o, &notify);
  ASSERT_TRUE(d->wait_ready(T(30))) << d->log();
  EXPECT_TRUE(notify.seen("STATUS=idle"));

  Client c(o.socket);
  ASSERT_TRUE(c.connected());
  json r = c.call("status");
  ASSERT_TRUE(r.value("ok", false)) << r.dump();
  EXPECT_EQ(r["state"], "idle");
  EXPECT_GT(r["memory"]["vm_rss_kib"].get<long long>(), 0);
  EXPECT_GE(r["memory"]["vm_hwm_kib"].get<long long>(), r["memory"]["vm_rss_kib"].get<long long>());
  r = c.call("user.add", {{"name", "Ann"}, {"sex", "f"}, {"birth_year", 1970}});
  ASSERT_TRUE(r.value("ok", false)) << r.dump();
  const long long ann = r["user_id"];
  EXPECT_EQ(c.call("user.add", {{"name", "Ann"}})["error"]["code"], "conflict");
  ASSERT_TRUE(c.call("subscribe").value("ok", false));

  // Scan 1: the person (1-person): stored, and exactly the in-process pipeline's result.
  r = c.call("scan.start", {{"user", "Ann"}});
  ASSERT_TRUE(r.value("ok", false)) << r.dump();
  const long long attempt = r["attempt"];
  EXPECT_EQ(c.call("scan.start", {{"user", ann}})["error"]["code"], "busy");
  auto ev = c.event("scan", T(120));
  ASSERT_TRUE(ev.has_value()) << d->log();
  EXPECT_EQ((*ev)["attempt"], attempt);
  ASSERT_EQ((*ev)["outcome"], "stored") << ev->dump() << d->log();
  const json stored = (*ev)["scan"];
  const nlohmann::ordered_json expected = in_process_scan(recordings().person);
  ASSERT_TRUE(expected.contains("morpho_e")) << expected.dump();
  for (auto it = expected.begin(); it != expected.end(); ++it) {
    EXPECT_EQ(stored[it.key()], json(it.value())) << "key " << it.key();
  }
  // The mesh and landmark files exist and match their hashes.
  const fs::path mesh = o.state_dir / "files" / (stored["mesh_sha256"].get<std::string>() + ".ply");
  EXPECT_EQ(storage::sha256_hex(file_bytes(mesh)), stored["mesh_sha256"]);
  EXPECT_EQ(c.call("scan.get", {{"scan", stored["id"]}})["scan"], stored);

  // Scan 2: nobody there (2-nobody): refused with a reason, nothing measured.
  r = c.call("scan.start", {{"user", ann}});
  ASSERT_TRUE(r.value("ok", false)) << r.dump();
  ev = c.event("scan", T(60));
  ASSERT_TRUE(ev.has_value());
  EXPECT_EQ((*ev)["outcome"], "refused");
  EXPECT_EQ((*ev)["reason"], "no head in view in any of the 10 frames");
  json h = c.call("history", {{"user", "Ann"}});
  ASSERT_EQ(h["scans"].size(), 1u) << h.dump();
  EXPECT_EQ(h["scans"][0]["morpho_e"], stored["morpho_e"]);
  h = c.call("history", {{"user", ann}, {"attempts", true}});
  ASSERT_EQ(h["scans"].size(), 2u);
  EXPECT_EQ(h["scans"][1]["outcome"], "refused");
  EXPECT_FALSE(h["scans"][1].contains("morpho_e"));
  r = c.call("reference.add", {{"user", ann}, {"kind", "weight"}, {"value", 72.5}, {"unit", "kg"}});
  ASSERT_TRUE(r.value("ok", false)) << r.dump();
  EXPECT_EQ(c.call("reference.add", {{"user", ann}, {"kind", "weight"}, {"value", 72.5}, {"unit", "cm"}})["error"]["code"], "bad_request");
  r = c.call("backup");
  ASSERT_TRUE(r.value("ok", false)) << r.dump();
  EXPECT_TRUE(fs::exists(r["path"].get<std::string>()));

  EXPECT_EQ(d->terminate(T(30)), 0) << d->log();
  EXPECT_TRUE(notify.wait_for("STOPPING=1", T(5)));

  // The same state directory after a restart: everything is still there.
  d = std::make_unique<Daemon>(o, &notify);
  ASSERT_TRUE(d->wait_ready(T(30))) << d->log();
  Client c2(o.socket);
  h = c2.call("history", {{"user", "Ann"}});
  ASSERT_EQ(h["scans"].size(), 1u) << h.dump();
  EXPECT_EQ(h["scans"][0], stored);
  ASSERT_EQ(h["references"].size(), 1u);
  EXPECT_DOUBLE_EQ(h["references"][0]["value_si"].get<double>(), 72.5);
  EXPECT_TRUE(c2.call("user.delete", {{"user", ann}}).value("ok", false));
  EXPECT_FALSE(fs::exists(mesh));
  EXPECT_EQ(c2.call("history", {{"user", ann}})["error"]["code"], "not_found");
  EXPECT_EQ(d->terminate(T(30)), 0);
}

TEST(Daemon, CancelTimeoutAndStopEndAScanWithoutMeasurements) {
  TempDir dir;
  DaemonOptions o = with_models(test_daemon(dir.path(), recordings().nobody_long));
  o.settings.push_back("replay_rate_hz=30");  // paced: the scan lasts long enough to cancel
  o.settings.push_back("head_wait_s=1");
  auto d = std::make_unique<Daemon>(o);
  ASSERT_TRUE(d->wait_ready(T(30))) << d->log();
  Client c(o.socket);
  const long long u = c.call("user.add", {{"name", "Bo"}})["user_id"];
  ASSERT_TRUE(c.call("subscribe").value("ok", false));
  ASSERT_TRUE(c.call("scan.start", {{"user", u}}).value("ok", false));
  const json cancel = c.call("scan.cancel");
  EXPECT_TRUE(cancel.value("cancelled", false)) << cancel.dump();
  auto ev = c.event("scan", T(30));
  ASSERT_TRUE(ev.has_value());
  EXPECT_EQ((*ev)["outcome"], "cancelled");
  EXPECT_FALSE(c.call("scan.cancel").value("cancelled", true));  // nothing left to cancel

  // Nobody for 1.5 s at 30 Hz, the head wait 1 s: a timeout.
  ASSERT_TRUE(c.call("scan.start", {{"user", u}}).value("ok", false));
  ev = c.event("scan", T(30));
  ASSERT_TRUE(ev.has_value());
  EXPECT_EQ((*ev)["outcome"], "timeout") << ev->dump();
  const json h = c.call("history", {{"user", u}, {"attempts", true}});
  ASSERT_EQ(h["scans"].size(), 2u);
  for (const json& s : h["scans"]) EXPECT_FALSE(s.contains("morpho_e"));
  EXPECT_EQ(c.call("history", {{"user", u}})["scans"].size(), 0u);
  EXPECT_EQ(d->terminate(T(30)), 0);
}

TEST(Daemon, SigtermDuringAScanStoresItWhollyOrNotAtAll) {
  TempDir dir;
  NotifyListener notify(dir.path() / "notify.sock");
  DaemonOptions o = with_models(test_daemon(dir.path(), recordings().person));
  auto d = std::make_unique<Daemon>(o, &notify);
  ASSERT_TRUE(d->wait_ready(T(30))) << d->log();
  Client c(o.socket);
  const long long u = c.call("user.add", {{"name", "Cy"}})["user_id"];
  ASSERT_TRUE(c.call("subscribe").value("ok", false));
  ASSERT_TRUE(c.call("scan.start", {{"user", u}}).value("ok", false));
  // Stop while the worker processes (or, on a fast machine, just after).
  for (;;) {
    auto ev = c.event("state", T(60));
    ASSERT_TRUE(ev.has_value()) << d->log();
    if ((*ev)["state"] == "processing") break;
  }
  EXPECT_EQ(d->terminate(T(60)), 0) << d->log();
  EXPECT_TRUE(notify.wait_for("STOPPING=1", T(5)));
  // Whatever was stored is whole: every stored scan has its measurements and files.
  storage::StoreConfig sc;
  sc.state_dir = o.state_dir;
  auto store = storage::MeasurementStore::open(sc);
  ASSERT_TRUE(store.ok()) << store.error().message;
  auto scans = store->list_scans(storage::UserId{u}, 0, std::numeric_limits<std::int64_t>::max(), false);
  ASSERT_TRUE(scans.ok());
  for (const storage::Scan& s : *scans) {
    if (s.outcome == storage::ScanOutcome::kStored) {
      EXPECT_TRUE(s.measurements.has_value());
      EXPECT_FALSE(s.mesh_sha256.empty());
    } else {
      EXPECT_FALSE(s.measurements.has_value());
      EXPECT_TRUE(s.mesh_sha256.empty());
    }
  }
  auto files = store->verify_files();
  EXPECT_TRUE(files.ok()) << files.error().message;
}

TEST(Daemon, RefusesToStartOnACorruptDatabaseAndKeepsIt) {
  TempDir dir;
  DaemonOptions o = with_models(test_daemon(dir.path(), recordings().nobody));
  fs::create_directories(o.state_dir);
  const std::string garbage(8192, 'x');
  ASSERT_TRUE(write_file_atomic(o.state_dir / "facemorph.db", garbage).ok());
  Daemon d(o);
  EXPECT_EQ(d.wait_exit(T(30)), 3) << d.log();
  EXPECT_NE(d.log().find("database"), std::string::npos) << d.log();
  EXPECT_EQ(file_bytes(o.state_dir / "facemorph.db"), garbage);

  DaemonOptions bad = o;
  bad.state_dir = dir.path() / "state2";
  bad.settings.push_back("no_such_key=1");
  Daemon d2(bad);
  EXPECT_EQ(d2.wait_exit(T(30)), 2) << d2.log();
  DaemonOptions missing = test_daemon(dir.path(), recordings().nobody);
  missing.state_dir = dir.path() / "state3";
  missing.settings.push_back("shape_model=/nonexistent/model.fmssm");
  Daemon d3(missing);
  EXPECT_EQ(d3.wait_exit(T(30)), 4) << d3.log();
}

TEST(Daemon, MalformedRequestsAndHostileClientsGetErrorsAndDoNotStallOthers) {
  TempDir dir;
  DaemonOptions o = with_models(test_daemon(dir.path(), recordings().nobody));
  o.settings.push_back("max_clients=4");
  o.settings.push_back("client_idle_timeout_s=1");
  o.settings.push_back("client_output_limit_bytes=65536");
  Daemon d(o);
  ASSERT_TRUE(d.wait_ready(T(30))) << d.log();
  Client c(o.socket);
  c.send_raw("this is not json\n");
  EXPECT_EQ((*c.next(T(10)))["error"]["code"], "bad_request");
  c.send_raw("{\"v\":1,\"id\":5,\"op\":\"format.disk\"}\n");
  json r = *c.next(T(10));
  EXPECT_EQ(r["error"]["code"], "unknown_op");
  EXPECT_EQ(r["id"], 5);
  c.send_raw("{\"v\":1,\"op\":\"user.get\",\"user\":[]}\n[]\n{\"v\":7,\"op\":\"status\"}\n");
  EXPECT_EQ((*c.next(T(10)))["error"]["code"], "bad_request");
  EXPECT_EQ((*c.next(T(10)))["error"]["code"], "bad_request");
  EXPECT_EQ((*c.next(T(10)))["error"]["code"], "unsupported_version");
  EXPECT_EQ(c.call("user.get", {{"user", 99}})["error"]["code"], "not_found");
  EXPECT_TRUE(c.call("status").value("ok", false));  // the connection still works

  {  // a line over 64 KiB: too_large, then closed
    Client big(o.socket);
    big.send_raw(std::string(70 * 1024, 'a'));
    auto m = big.next(T(10));
    ASSERT_TRUE(m.has_value());
    EXPECT_EQ((*m)["error"]["code"], "too_large");
    EXPECT_TRUE(big.closed_by_peer(T(5)));
  }
  {  // a client that sends and never reads: disconnected once 64 KiB of replies wait for it
    Client slow(o.socket);
    std::string many;
    for (int i = 0; i < 2000; ++i) many += "{\"v\":1,\"op\":\"status\"}\n";
    std::thread writer([&] {
      for (int k = 0; k < 20; ++k) slow.send_raw(many);
    });
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    EXPECT_TRUE(c.call("status", json::object(), T(10)).value("ok", false));  // others are answered meanwhile
    writer.join();
    EXPECT_TRUE(slow.closed_by_peer(T(10)));
    EXPECT_NE(d.log().find("does not read its replies"), std::string::npos) << d.log();
  }
  EXPECT_TRUE(c.call("status", json::object(), T(10)).value("ok", false));
  {  // max_clients = 4: c plus three more; the fifth is refused
    Client a(o.socket), b(o.socket), e(o.socket);
    ASSERT_TRUE(a.call("status").value("ok", false));
    ASSERT_TRUE(b.call("status").value("ok", false));
    ASSERT_TRUE(e.call("status").value("ok", false));
    Client f(o.socket);
    auto m = f.next(T(10));
    ASSERT_TRUE(m.has_value());
    EXPECT_EQ((*m)["error"]["code"], "busy");
  }
  // Idle for longer than client_idle_timeout_s: closed. (The four clients above may not all be
  // gone yet: their slots free as the daemon sees them close.)
  std::unique_ptr<Client> idle;
  for (int attempt = 0; attempt < 100; ++attempt) {
    idle = std::make_unique<Client>(o.socket);
    if (idle->call("status").value("ok", false)) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_TRUE(idle->call("status").value("ok", false));
  EXPECT_TRUE(idle->closed_by_peer(T(5)));
  EXPECT_EQ(d.terminate(T(30)), 0);
}

// Runs `body` in a child with the given uid and groups; returns what the child reports ("" = all
// checks passed).
std::string as_peer(uid_t uid, std::vector<gid_t> groups, const std::function<std::string()>& body) {
  int p[2];
  if (::pipe(p) != 0) return "pipe";
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::close(p[0]);
    std::string out;
    const gid_t primary = groups.empty() ? static_cast<gid_t>(65534) : groups[0];
    if (::setgroups(groups.size(), groups.data()) != 0 || ::setgid(primary) != 0 || ::setuid(uid) != 0) {
      out = "cannot drop privileges";
    } else {
      out = body();
    }
    (void)!::write(p[1], out.data(), out.size());
    ::_exit(0);
  }
  ::close(p[1]);
  std::string out;
  char buf[4096];
  ssize_t n;
  while ((n = ::read(p[0], buf, sizeof buf)) > 0) out.append(buf, static_cast<std::size_t>(n));
  ::close(p[0]);
  int st = 0;
  ::waitpid(pid, &st, 0);
  return out;
}

std::string expect_code(const json& reply, const std::string& code, const std::string& what) {
  const std::string got = reply.value("ok", false) ? "ok" : reply["error"].value("code", std::string("?"));
  return got == code ? "" : what + ": expected " + code + ", got " + reply.dump() + "; ";
}

TEST(Daemon, PeersSeeAndDoOnlyWhatTheirGroupsAllow) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to run clients as other uids";
  TempDir dir;
  ::chmod(dir.path().c_str(), 0755);
  DaemonOptions o = with_models(test_daemon(dir.path(), recordings().nobody));
  o.settings.push_back("socket_mode=0666");  // the file lets everyone connect: the daemon decides
  Daemon d(o);
  ASSERT_TRUE(d.wait_ready(T(30))) << d.log();
  const fs::path sock = o.socket;
  constexpr gid_t kUsers = 4242, kAdmins = 4343;
  // uid 5001 enrols A1; uid 5002 (same group) must not see it.
  EXPECT_EQ(as_peer(5001, {kUsers},
                    [&] {
                      Client c(sock);
                      std::string e;
                      const json r = c.call("user.add", {{"name", "A1"}});
                      e += expect_code(r, "ok", "user.add");
                      e += expect_code(c.call("user.list"), "ok", "user.list");
                      if (c.call("user.list")["users"].size() != 1) e += "5001 sees other users; ";
                      e += expect_code(c.call("user.add", {{"name", "A2"}, {"owner_uid", 0}}), "forbidden", "owner_uid");
                      e += expect_code(c.call("backup"), "forbidden", "backup");
                      e += expect_code(c.call("user.delete", {{"user", "A1"}}), "forbidden", "user.delete");
                      return e;
                    }),
            "");
  EXPECT_EQ(as_peer(5002, {kUsers},
                    [&] {
                      Client c(sock);
                      std::string e;
                      if (!c.call("user.list")["users"].empty()) e += "5002 sees 5001's user; ";
                      e += expect_code(c.call("user.get", {{"user", "A1"}}), "not_found", "user.get");
                      e += expect_code(c.call("history", {{"user", "A1"}}), "not_found", "history");
                      e += expect_code(c.call("scan.start", {{"user", "A1"}}), "not_found", "scan.start");
                      e += expect_code(c.call("reference.add", {{"user", "A1"}, {"kind", "weight"}, {"value", 70}, {"unit", "kg"}}),
                                       "not_found", "reference.add");
                      return e;
                    }),
            "");
  EXPECT_EQ(as_peer(5003, {},
                    [&] {
                      Client c(sock);
                      return expect_code(c.call("status"), "forbidden", "status") +
                             expect_code(c.call("user.list"), "forbidden", "user.list");
                    }),
            "");
  EXPECT_EQ(as_peer(5004, {kAdmins},
                    [&] {
                      Client c(sock);
                      std::string e;
                      if (c.call("user.list")["users"].size() != 1) e += "the admin does not see A1; ";
                      e += expect_code(c.call("user.get", {{"user", "A1"}}), "ok", "admin user.get");
                      return e;
                    }),
            "");
  Client root(sock);
  EXPECT_EQ(root.call("user.list")["users"].size(), 1u);
  EXPECT_EQ(root.call("user.list")["users"][0]["owner_uid"], 5001);
  EXPECT_EQ(d.terminate(T(30)), 0);
}

// The whole credential matrix (issue 20 section 4; docs/PROMISES.md "Who may do what"): every
// operation from root, an admin-group member, a user-group member owning a user, one owning none
// and an unrelated uid, each a child process with its own uid and groups; the reply codes exactly
// the documented ones, and each refusal logged with uid and op but none of the request's content.
TEST(Daemon, TheCredentialMatrixIsExactlyTheDocumentedOne) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to run clients as other uids";
  TempDir dir;
  ::chmod(dir.path().c_str(), 0755);
  DaemonOptions o = with_models(test_daemon(dir.path(), recordings().nobody_long));
  o.settings.push_back("socket_mode=0666");
  o.settings.push_back("head_wait_s=30");  // scans started here wait for a head until cancelled
  Daemon d(o);
  ASSERT_TRUE(d.wait_ready(T(30))) << d.log();
  const fs::path sock = o.socket;
  constexpr gid_t kUsers = 4242, kAdmins = 4343;
  constexpr uid_t kOwner = 5001, kOther = 5002, kStranger = 5003, kAdmin = 5004;
  Client root(sock);
  const long long a1 = root.call("user.add", {{"name", "A1"}, {"owner_uid", kOwner}})["user_id"];
  const long long r1 = root.call("user.add", {{"name", "R1"}})["user_id"];
  // One attempt of A1's on record (scan.get): started and cancelled.
  ASSERT_TRUE(root.call("scan.start", {{"user", a1}}).value("ok", false));
  ASSERT_TRUE(root.call("scan.cancel").value("ok", false));
  const auto wait_idle = [&] {
    for (int i = 0; i < 500; ++i) {
      if (root.call("status")["state"] == "idle") return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return false;
  };
  ASSERT_TRUE(wait_idle());
  const json attempts = root.call("history", {{"user", a1}, {"attempts", true}});
  ASSERT_EQ(attempts["scans"].size(), 1u) << attempts.dump();
  const long long a1_scan = attempts["scans"][0]["id"];

  struct Peer {
    const char* who;
    uid_t uid;
    std::vector<gid_t> groups;
  };
  const std::vector<Peer> peers = {{"root", 0, {0}}, {"admin", kAdmin, {kAdmins}}, {"owner", kOwner, {kUsers}},
                                   {"other", kOther, {kUsers}}, {"stranger", kStranger, {}}};
  // op -> expected code per peer (root, admin, owner, other, stranger).
  struct Row {
    std::string op;
    std::array<const char*, 5> expect;
  };
  const std::vector<Row> rows = {
      {"status", {"ok", "ok", "ok", "ok", "forbidden"}},
      {"subscribe", {"ok", "ok", "ok", "ok", "forbidden"}},
      {"user.list", {"ok", "ok", "ok", "ok", "forbidden"}},
      {"user.get", {"ok", "ok", "ok", "not_found", "forbidden"}},
      {"history", {"ok", "ok", "ok", "not_found", "forbidden"}},
      {"scan.get", {"ok", "ok", "ok", "not_found", "forbidden"}},
      {"reference.add", {"ok", "ok", "ok", "not_found", "forbidden"}},
      {"user.add", {"ok", "ok", "ok", "ok", "forbidden"}},
      {"user.add for another uid", {"ok", "ok", "forbidden", "forbidden", "forbidden"}},
      {"scan.start (then its own cancel)", {"ok", "ok", "ok", "not_found", "forbidden"}},
      {"scan.cancel of root's scan", {"ok", "ok", "forbidden", "forbidden", "forbidden"}},
      {"user.delete", {"ok", "ok", "forbidden", "forbidden", "forbidden"}},
      {"backup", {"ok", "ok", "forbidden", "forbidden", "forbidden"}},
  };
  const auto code_of = [](const json& r) { return r.value("ok", false) ? std::string("ok") : r["error"].value("code", std::string("?")); };
  for (std::size_t p = 0; p < peers.size(); ++p) {
    const Peer& peer = peers[p];
    for (const Row& row : rows) {
      // Per peer and op: a fresh victim for user.delete, root's scan for scan.cancel.
      long long victim = 0;
      if (row.op == "user.delete") victim = root.call("user.add", {{"name", "V-" + std::string(peer.who)}, {"owner_uid", kOwner}})["user_id"];
      if (row.op == "scan.cancel of root's scan") {
        ASSERT_TRUE(root.call("scan.start", {{"user", r1}}).value("ok", false));
      }
      const std::string got = as_peer(peer.uid, peer.groups, [&]() -> std::string {
        Client c(sock);
        json r;
        if (row.op == "status" || row.op == "subscribe" || row.op == "user.list" || row.op == "backup") r = c.call(row.op);
        else if (row.op == "user.get" || row.op == "history") r = c.call(row.op, {{"user", a1}});
        else if (row.op == "scan.get") r = c.call(row.op, {{"scan", a1_scan}});
        else if (row.op == "reference.add") r = c.call(row.op, {{"user", a1}, {"kind", "weight"}, {"value", 71.5}, {"unit", "kg"}});
        else if (row.op == "user.add") r = c.call(row.op, {{"name", "Secret-Name-" + std::string(peer.who)}});
        else if (row.op == "user.add for another uid") r = c.call("user.add", {{"name", "Secret-For-" + std::string(peer.who)}, {"owner_uid", 4242}});
        else if (row.op == "scan.start (then its own cancel)") {
          r = c.call("scan.start", {{"user", a1}});
          if (r.value("ok", false) && code_of(c.call("scan.cancel")) != "ok") return "its own cancel failed";
        } else if (row.op == "scan.cancel of root's scan") r = c.call("scan.cancel");
        else if (row.op == "user.delete") r = c.call(row.op, {{"user", victim}});
        return code_of(r);
      });
      EXPECT_EQ(got, row.expect[p]) << row.op << " from " << peer.who;
      if (row.op == "scan.cancel of root's scan") (void)root.call("scan.cancel");
      ASSERT_TRUE(wait_idle()) << row.op << " from " << peer.who;
    }
  }
  // The owner sees A1 (and its delete victims), the other user sees nobody.
  EXPECT_EQ(as_peer(kOther, {kUsers}, [&] { Client c(sock); return std::to_string(c.call("user.list")["users"].size()); }), "1")
      << "the other user sees only the user it enrolled itself";
  // Refusals are logged with uid and op, never with the request's content.
  const std::string log = d.log();
  EXPECT_NE(log.find("refused: uid 5003 asked for status"), std::string::npos) << log;
  EXPECT_NE(log.find("refused: uid 5001 asked for backup"), std::string::npos) << log;
  EXPECT_EQ(log.find("Secret-For"), std::string::npos) << "a refused request's content is in the log";
  EXPECT_EQ(d.terminate(T(30)), 0);
}

// The state directory nearly full (issue 20 section 2), shown by asking for more free space than
// the disk has: status says so and scan.start is refused with a reason, before a write can fail;
// reads and enrolment go on.
TEST(Daemon, ALowStateDirectoryRefusesNewScansAndStatusSaysSo) {
  TempDir dir;
  DaemonOptions o = with_models(test_daemon(dir.path(), recordings().nobody));
  o.settings.push_back("state_min_free_mb=1073741824");  // 1 PiB: more than any disk here
  Daemon d(o);
  ASSERT_TRUE(d.wait_ready(T(30))) << d.log();
  Client c(o.socket);
  const json st = c.call("status");
  ASSERT_TRUE(st.value("ok", false)) << st.dump();
  EXPECT_TRUE(st["storage"]["low"].get<bool>()) << st.dump();
  EXPECT_GT(st["storage"]["free_bytes"].get<long long>(), 0);
  const long long u = c.call("user.add", {{"name", "Lo"}})["user_id"];
  const json r = c.call("scan.start", {{"user", u}});
  EXPECT_EQ(r["error"]["code"], "storage") << r.dump();
  EXPECT_NE(r["error"].value("message", std::string()).find("state_min_free_mb"), std::string::npos) << r.dump();
  EXPECT_TRUE(c.call("history", {{"user", u}}).value("ok", false));
  EXPECT_EQ(d.terminate(T(30)), 0);
  // With the default the same directory is not low.
  DaemonOptions o2 = with_models(test_daemon(dir.path(), recordings().nobody));
  Daemon d2(o2);
  ASSERT_TRUE(d2.wait_ready(T(30))) << d2.log();
  Client c2(o2.socket);
  EXPECT_FALSE(c2.call("status")["storage"]["low"].get<bool>());
  EXPECT_EQ(d2.terminate(T(30)), 0);
}

// Sensor faults through the replayed sensor (issue 20 section 2): frames all zero, all invalid
// (2047), noise, of the wrong size, and time stamps running backwards. Each scan ends with a
// reason and nothing is stored from it; the daemon serves on.
TEST(Daemon, BadFramesEndEachScanWithAReasonAndNothingStored) {
  TempDir dir;
  const fs::path root = dir.path() / "faults";
  const auto write_frames = [&](const std::string& name, int frames, const std::function<std::uint16_t(std::size_t, int)>& px) {
    RecordingSidecar sc;
    auto w = FakenectWriter::create(root / name, sc);
    ASSERT_TRUE(w) << w.error().message;
    std::vector<std::uint16_t> raw(static_cast<std::size_t>(sc.intrinsics.width * sc.intrinsics.height));
    for (int i = 0; i < frames; ++i) {
      for (std::size_t k = 0; k < raw.size(); ++k) raw[k] = px(k, i);
      ASSERT_TRUE(w->write_depth(raw, i / 30.0, static_cast<std::uint32_t>(i) * 2000000u));
    }
    ASSERT_TRUE(w->finish());
  };
  write_frames("1-zeros", 30, [](std::size_t, int) { return std::uint16_t{0}; });
  write_frames("2-invalid", 30, [](std::size_t, int) { return std::uint16_t{2047}; });
  write_frames("3-noise", 30, [](std::size_t k, int i) { return static_cast<std::uint16_t>((k * 2654435761u + static_cast<std::size_t>(i) * 40503u) % 2048u); });
  {  // 4: the person's frames rewritten 320x240 (the wrong size for the sensor's intrinsics)
    const fs::path src = recordings().person, dst = root / "4-wrong-size";
    fs::create_directories(dst);
    fs::copy_file(src / "facemorph.json", dst / "facemorph.json");
    std::ofstream index(dst / "INDEX.txt");
    std::ifstream in(src / "INDEX.txt");
    std::string line;
    while (std::getline(in, line)) {
      if (line.empty() || line[0] != 'd') continue;
      std::ofstream(dst / line, std::ios::binary) << "P5 320 240 65535\n" << std::string(320 * 240 * 2, '\x01');
      index << line << "\n";
    }
  }
  {  // 5: the person's frames with time stamps running backwards
    const fs::path src = recordings().person, dst = root / "5-backwards";
    fs::create_directories(dst);
    fs::copy_file(src / "facemorph.json", dst / "facemorph.json");
    std::ifstream in(src / "INDEX.txt");
    std::vector<std::string> frames;
    std::string line;
    while (std::getline(in, line)) {
      if (!line.empty() && line[0] == 'd') frames.push_back(line);
    }
    std::ofstream index(dst / "INDEX.txt");
    for (std::size_t i = 0; i < frames.size(); ++i) {
      char name[96];
      std::snprintf(name, sizeof name, "d-%f-%u.pgm", 10.0 - static_cast<double>(i) / 30.0, static_cast<unsigned>(frames.size() - i) * 2000000u);
      fs::create_hard_link(src / frames[i], dst / name);
      index << name << "\n";
    }
  }
  DaemonOptions o = with_models(test_daemon(dir.path(), root));
  o.settings.push_back("head_wait_s=2");
  Daemon d(o);
  ASSERT_TRUE(d.wait_ready(T(30))) << d.log();
  Client c(o.socket);
  const long long u = c.call("user.add", {{"name", "Faulty"}})["user_id"];
  ASSERT_TRUE(c.call("subscribe").value("ok", false));
  std::size_t started = 0;
  for (const char* which : {"zeros", "invalid", "noise", "wrong size", "backwards"}) {
    const json r = c.call("scan.start", {{"user", u}});
    if (!r.value("ok", false)) {  // a recording with no usable frame at all is refused at the start
      EXPECT_EQ(r["error"]["code"], "no_sensor") << which << ": " << r.dump();
      EXPECT_NE(r["error"].value("message", std::string()).find("no usable depth frame"), std::string::npos) << r.dump();
      continue;
    }
    ++started;
    auto ev = c.event("scan", T(120));
    ASSERT_TRUE(ev.has_value()) << which << ": " << d.log();
    EXPECT_NE((*ev)["outcome"], "stored") << which << ": " << ev->dump();
    EXPECT_FALSE((*ev).value("reason", std::string()).empty()) << which << ": " << ev->dump();
    std::printf("  %-10s -> %s: %s\n", which, (*ev)["outcome"].get<std::string>().c_str(), (*ev).value("reason", std::string()).c_str());
  }
  EXPECT_EQ(c.call("history", {{"user", u}})["scans"].size(), 0u) << "a measurement was stored from a bad scan";
  EXPECT_EQ(c.call("history", {{"user", u}, {"attempts", true}})["scans"].size(), started);
  EXPECT_GE(started, 4u);
  EXPECT_TRUE(c.call("status").value("ok", false));
  EXPECT_EQ(d.terminate(T(30)), 0);
}

// A write that fails under the daemon (issue 20 section 2): files/ replaced by a plain file while
// the daemon runs, so the stored scan's mesh cannot be written. The scan ends "failed" with the
// store's one-line reason, no row refers to a missing file, reads go on, the daemon does not
// exit; with files/ back, the next scan is stored.
TEST(Daemon, AStoreWriteThatFailsFailsTheScanWithAReasonAndTheDaemonGoesOn) {
  TempDir dir;
  DaemonOptions o = with_models(test_daemon(dir.path(), recordings().person));
  Daemon d(o);
  ASSERT_TRUE(d.wait_ready(T(30))) << d.log();
  Client c(o.socket);
  const long long u = c.call("user.add", {{"name", "Io"}})["user_id"];
  ASSERT_TRUE(c.call("subscribe").value("ok", false));
  const fs::path files = o.state_dir / "files", aside = o.state_dir / "files.aside";
  fs::rename(files, aside);
  std::ofstream(files) << "not a directory";
  ASSERT_TRUE(c.call("scan.start", {{"user", u}}).value("ok", false));
  auto ev = c.event("scan", T(120));
  ASSERT_TRUE(ev.has_value()) << d.log();
  EXPECT_EQ((*ev)["outcome"], "failed") << ev->dump();
  const std::string reason = (*ev).value("reason", std::string());
  EXPECT_EQ(reason.rfind("storage: store: ", 0), 0u) << reason;
  EXPECT_EQ(reason.find('\n'), std::string::npos) << reason;
  EXPECT_TRUE(c.call("status").value("ok", false));
  EXPECT_EQ(c.call("history", {{"user", u}})["scans"].size(), 0u);
  fs::remove(files);
  fs::rename(aside, files);
  ASSERT_TRUE(c.call("scan.start", {{"user", u}}).value("ok", false));
  ev = c.event("scan", T(120));
  ASSERT_TRUE(ev.has_value()) << d.log();
  EXPECT_EQ((*ev)["outcome"], "stored") << ev->dump();
  EXPECT_EQ(d.terminate(T(30)), 0);
  storage::StoreConfig sc;
  sc.state_dir = o.state_dir;
  auto store = storage::MeasurementStore::open(sc);
  ASSERT_TRUE(store.ok()) << store.error().message;
  auto checked = store->verify_files();
  EXPECT_TRUE(checked.ok()) << checked.error().message;
}

// The daemon's thread named `name` (its comm), or -1.
pid_t thread_named(pid_t pid, const std::string& name) {
  std::error_code ec;
  for (const auto& e : fs::directory_iterator("/proc/" + std::to_string(pid) + "/task", ec)) {
    std::ifstream f(e.path() / "comm");
    std::string comm;
    std::getline(f, comm);
    if (comm == name) return static_cast<pid_t>(std::stol(e.path().filename().string()));
  }
  return -1;
}

// A hung pipeline (issue 20 section 2): the scan worker thread alone is stopped from outside
// (ptrace: PTRACE_SEIZE + PTRACE_INTERRUPT stop one thread, SIGSTOP would stop the process). The
// event loop still answers on the socket, but WATCHDOG=1 stops (systemd then restarts the daemon,
// WatchdogSec in the unit) and the log says why; the worker let go, the pings resume.
TEST(Daemon, AHungWorkerStopsTheWatchdogWhileTheSocketStillAnswers) {
  TempDir dir;
  NotifyListener notify(dir.path() / "notify.sock");
  DaemonOptions o = with_models(test_daemon(dir.path(), recordings().nobody));
  o.env["WATCHDOG_USEC"] = "400000";  // a ping every 200 ms
  Daemon d(o, &notify);
  ASSERT_TRUE(d.wait_ready(T(30))) << d.log();
  ASSERT_TRUE(notify.wait_for("WATCHDOG=1", T(5)));
  const pid_t worker = thread_named(d.pid(), "fm-worker");
  ASSERT_GT(worker, 0) << "no thread named fm-worker";
  if (::ptrace(PTRACE_SEIZE, worker, nullptr, nullptr) != 0) GTEST_SKIP() << "ptrace is not allowed here: " << std::strerror(errno);
  ASSERT_EQ(::ptrace(PTRACE_INTERRUPT, worker, nullptr, nullptr), 0) << std::strerror(errno);
  int st = 0;
  ASSERT_EQ(::waitpid(worker, &st, __WALL), worker);
  (void)notify.wait_for("NEVER=1", 0.5);  // reads what is queued: a ping answered before the stop may still come
  notify.clear();
  EXPECT_FALSE(notify.wait_for("WATCHDOG=1", 1.5)) << "the watchdog is fed while the worker is stopped";
  Client c(o.socket);
  EXPECT_TRUE(c.call("status", json::object(), T(5)).value("ok", false)) << "the event loop must still answer";
  EXPECT_NE(d.log().find("the scan worker does not answer"), std::string::npos) << d.log();
  ASSERT_EQ(::ptrace(PTRACE_DETACH, worker, nullptr, nullptr), 0) << std::strerror(errno);
  EXPECT_TRUE(notify.wait_for("WATCHDOG=1", T(5))) << "the pings resume once the worker runs";
  EXPECT_EQ(d.terminate(T(30)), 0);
}

// A thread's scheduling policy and nice value from /proc (fields 41 and 19 of its stat, counted
// after the command's closing parenthesis, which may itself hold spaces).
std::pair<int, int> policy_and_nice(pid_t pid, pid_t tid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/task/" + std::to_string(tid) + "/stat");
  std::string s((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  std::istringstream rest(s.substr(s.rfind(')') + 2));  // field 3 on
  std::vector<std::string> fields(3);  // fields[k] is field k
  for (std::string x; rest >> x;) fields.push_back(x);
  if (fields.size() <= 41) return {-1, -100};
  return {std::stoi(fields[41]), std::stoi(fields[19])};
}

// The scan pipeline yields the core to the socket's loop (issue 20 section 4: the p99 latency
// while a scan is processed): the worker thread runs SCHED_BATCH worker_nice below the loop
// thread, which keeps the daemon's own priority (here 0: the unit's Nice=-5 is not applied).
TEST(Daemon, TheScanWorkerRunsBelowTheSocketsLoop) {
  for (const int nice : {5, 3}) {
    TempDir dir;
    DaemonOptions o = with_models(test_daemon(dir.path(), recordings().nobody));
    std::erase(o.settings, kTestWorkerNice);  // the harness's; 5 is the daemon's default
    if (nice != 5) o.settings.push_back("worker_nice=" + std::to_string(nice));
    Daemon d(o);
    ASSERT_TRUE(d.wait_ready(T(30))) << d.log();
    pid_t worker = -1;
    std::pair<int, int> w{-1, -100};
    for (int i = 0; i < 250 && w.second != nice; ++i) {  // the thread names itself and sets them as it starts
      if (worker <= 0) worker = thread_named(d.pid(), "fm-worker");
      if (worker > 0) w = policy_and_nice(d.pid(), worker);
      if (w.second != nice) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ASSERT_GT(worker, 0) << "no thread named fm-worker";
    EXPECT_EQ(w.first, SCHED_BATCH) << "worker_nice " << nice;
    EXPECT_EQ(w.second, nice);
    const std::pair<int, int> loop = policy_and_nice(d.pid(), d.pid());
    EXPECT_EQ(loop.first, SCHED_OTHER);
    EXPECT_EQ(loop.second, 0);
    EXPECT_EQ(d.terminate(T(30)), 0);
  }
}

TEST(Daemon, DefaultSocketIsForItsGroupOnlyAndTheWatchdogIsFed) {
  TempDir dir;
  NotifyListener notify(dir.path() / "notify.sock");
  DaemonOptions o = with_models(test_daemon(dir.path(), recordings().nobody));
  o.settings.push_back("socket_group=4242");
  o.env["WATCHDOG_USEC"] = "400000";
  Daemon d(o, &notify);
  ASSERT_TRUE(d.wait_ready(T(30))) << d.log();
  struct stat st{};
  ASSERT_EQ(::stat(o.socket.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0660u);
  if (::geteuid() == 0) {
    EXPECT_EQ(st.st_gid, 4242u);  // only root may chown to a group it is not in
  }
  EXPECT_TRUE(notify.wait_for("WATCHDOG=1", T(5)));
  EXPECT_EQ(d.terminate(T(30)), 0);
}

// The Kinect path through libfreenect itself: the daemon with sensor=freenect runs against
// libfreenect's fakenect build (LD_LIBRARY_PATH=<libdir>/fakenect, FAKENECT_PATH=recording),
// which replays the recording behind the real API, paced by its time stamps. The paced copy
// (kPacedFrameHz: 100 ms a frame, 333 ms in the sanitizer build) lets the pipeline keep up, so
// that no frame is dropped on the host.
DaemonOptions fakenect_daemon(const fs::path& dir, const fs::path& recording, int scan_frames) {
  DaemonOptions o = with_models(test_daemon(dir, recording));
  o.sensor = "freenect";
  o.settings.push_back("scan_frames=" + std::to_string(scan_frames));
  o.env["LD_LIBRARY_PATH"] = FM_FAKENECT_LIBDIR;
  o.env["FAKENECT_PATH"] = recording.string();
  return o;
}

json scan_once(const DaemonOptions& o, const std::string& name) {
  Daemon d(o);
  if (!d.wait_ready(T(30))) return json{{"daemon", d.log()}};
  Client c(o.socket);
  const long long u = c.call("user.add", {{"name", name}})["user_id"];
  (void)c.call("subscribe");
  (void)c.call("scan.start", {{"user", u}});
  auto ev = c.event("scan", T(120));
  json out = ev ? *ev : json{{"no_event", d.log()}};
  out["daemon_exit"] = d.terminate(T(30));  // -1: killed by a signal (a crash) or hung
  out["daemon_log"] = d.log();
  return out;
}

TEST(Daemon, ScansThroughLibfreenectLikeTheReplayOfTheSameRecording) {
  TempDir dir;
  fs::create_directories(dir.path() / "a");
  fs::create_directories(dir.path() / "b");
  // 45 frames from the first fused: the capture completes before the 50-frame recording ends.
  const json live = scan_once(fakenect_daemon(dir.path() / "a", recordings().person_paced, 45), "Kai");
  DaemonOptions rep = with_models(test_daemon(dir.path() / "b", recordings().person_paced));
  rep.settings.push_back("scan_frames=45");
  const json replay = scan_once(rep, "Kai");
  ASSERT_EQ(replay.value("outcome", std::string()), "stored") << replay.dump();
  const long long dropped = live.value("frames_dropped", -1LL);
  std::fprintf(stderr, "freenect (fakenect, %.0f Hz): %lld frames read, %lld dropped\n", kPacedFrameHz, live.value("frames_read", -1LL), dropped);
  if (!std::string(FM_EMULATOR).empty()) {
    // Under qemu the pipeline is 10-30x slower than the sensor: frames are dropped (counted, as
    // they must be), and what is left may not make a trusted scan.
    EXPECT_GE(dropped, 0) << live.dump();
    return;
  }
  ASSERT_EQ(live.value("outcome", std::string()), "stored") << live.dump();
  EXPECT_EQ(dropped, 0);
  // The live path times frames by their arrival, the replay by the recording's stamps (the
  // Kalman filter's dt differs by the arrival jitter): the same frames, close results. 1 % is
  // several times the spread of repeated scans of one head (the repeatability study: 0.1 mm of
  // surface, a few 0.1 % of the measurements) and far below the fattening step between visits.
  for (const char* k : {"morpho_e", "morpho_g", "annuli", "ab", "d_eye_mm"}) {
    const double a = live["scan"][k].get<double>(), b = replay["scan"][k].get<double>();
    std::fprintf(stderr, "  %s: freenect / replay - 1 = %+.3f %%\n", k, 100.0 * (a / b - 1.0));
    EXPECT_NEAR(a / b, 1.0, 0.01) << k << ": freenect " << a << ", replay " << b;
  }
}

TEST(Daemon, AKinectThatGoesAwayEndsTheScanAndComesBack) {
  TempDir dir;
  // Longer than the recording: fakenect's stream ends mid-scan, as an unplugged Kinect's would.
  DaemonOptions o = fakenect_daemon(dir.path(), recordings().person, 400);
  Daemon d(o);
  ASSERT_TRUE(d.wait_ready(T(30))) << d.log();
  Client c(o.socket);
  const long long u = c.call("user.add", {{"name", "Lee"}})["user_id"];
  ASSERT_TRUE(c.call("subscribe").value("ok", false));
  ASSERT_TRUE(c.call("scan.start", {{"user", u}}).value("ok", false));
  auto ev = c.event("scan", T(60));
  ASSERT_TRUE(ev.has_value()) << d.log();
  EXPECT_EQ((*ev)["outcome"], "sensor_lost") << ev->dump();
  json st = c.call("status");
  EXPECT_TRUE(st.value("ok", false));  // the daemon serves on
  EXPECT_FALSE(st["sensor"]["available"].get<bool>()) << st.dump();
  // libusb's hot-plug is watched (a Kinect plugged in would be opened half a second after its
  // arrival); fakenect's replay is no USB device, so no event arrives and the 3 s retry finds it.
  EXPECT_EQ(st["sensor"]["hotplug"]["monitor"], "libusb") << st.dump();
  EXPECT_EQ(st["sensor"]["hotplug"]["arrived"], 0) << st.dump();
  EXPECT_EQ(c.call("scan.start", {{"user", u}})["error"]["code"], "no_sensor");
  EXPECT_EQ(c.call("history", {{"user", u}})["scans"].size(), 0u);  // nothing stored
  // The retry (every 3 s) finds it again (fakenect starts its recording over).
  bool back = false;
  for (int i = 0; i < 100 && !back; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    back = c.call("status")["sensor"]["available"].get<bool>();
  }
  EXPECT_TRUE(back) << d.log();
  EXPECT_TRUE(c.call("scan.start", {{"user", u}}).value("ok", false));
  EXPECT_TRUE(c.event("scan", T(60)).has_value());
  EXPECT_EQ(d.terminate(T(30)), 0) << d.log();
}

// OpenNI2 through the real daemon: .oni playback (sensor=oni:FILE, the OniFile driver) and a
// live device (sensor=openni2:Dummy, the DummyDevice driver through the frame ring).
//
// OpenNI2 2.2 writes .oni files only through openni::Recorder, which records the stream of an
// opened device, and the only device that opens on these machines is the DummyDevice (its
// frames are its own fixed pattern: 320x240, 2000 mm along the top row, no data elsewhere). So a
// head reaches OpenNI2 through an .oni file that the tests write record by record as that
// Recorder does (write_oni, tests/support/oni_recording.h), uncompressed: OniFile plays it
// behind the real libOpenNI2 API. The Dummy's own recordings check what the daemon does with a
// file OpenNI2 wrote itself: it opens it, says what it is in status, reads every frame of it in a
// scan (which ends without a head, nothing stored), and refuses a missing or unplayable file at
// start with one line. Not tested here: a live OpenNI2 sensor's frames and its unplugging (no
// such device; the Dummy cannot be unplugged).

// A head through OpenNI2: the millimetre twin of a simulated recording (the frames an OpenNI2
// sensor gives: `facemorph simulate --depth-format mm`), written as an .oni and played by OniFile,
// scans as the replay of that twin does. Same frames, same intrinsics (intrinsics = the twin's
// sidecar for both: an .oni keeps only the field of view, and OpenNI2 puts the principal point at
// the image centre, half a pixel from the simulated Kinect's), time stamps rounded to the .oni's
// microseconds: the measurements agree to rounding (1e-9 relative: the time stamps enter only
// the pose filter's step, which moves its prediction by far less than the ICP's tolerance). The
// millimetre frames against their disparity originals: tests/tools/depth_format_test.cpp.
TEST(Daemon, ScansAHeadThroughOpenNi2LikeTheReplayOfItsFrames) {
  TempDir dir;
  const fs::path mm = dir.path() / "mm", oni = dir.path() / "head.oni";
  auto head = tools::load_head(person_head());  // recordings().person, in millimetres
  ASSERT_TRUE(head.ok());
  tools::SimulationSpec spec = person_spec();
  spec.depth_format = "mm";
  ASSERT_TRUE(tools::write_simulated_recording(*head, spec, mm).ok());
  const int frames = oni_from_recording(mm, oni);
  ASSERT_EQ(frames, 50);
  const std::string intrinsics = "intrinsics=" + (mm / "facemorph.json").string();
  fs::create_directories(dir.path() / "a");
  fs::create_directories(dir.path() / "b");
  DaemonOptions through_oni = with_models(test_daemon(dir.path() / "a", mm));
  through_oni.sensor = "oni:" + oni.string();
  through_oni.settings.push_back(intrinsics);
  DaemonOptions replay = with_models(test_daemon(dir.path() / "b", mm));
  replay.settings.push_back(intrinsics);
  const json a = scan_once(through_oni, "Ona"), b = scan_once(replay, "Ona");
  ASSERT_EQ(b.value("outcome", std::string()), "stored") << b.dump();
  ASSERT_EQ(a.value("outcome", std::string()), "stored") << a.dump();
  EXPECT_EQ(a.value("frames_read", -1), frames) << a.dump();
  EXPECT_EQ(a.value("frames_dropped", -1), 0) << a.dump();
  for (const char* k : {"morpho_e", "morpho_g", "annuli", "ab", "d_eye_mm"}) {
    const double x = a["scan"][k].get<double>(), y = b["scan"][k].get<double>();
    std::fprintf(stderr, "  %s: OpenNI2 (.oni) %.9g, replay %.9g\n", k, x, y);
    EXPECT_NEAR(x / y, 1.0, 1e-9) << k;
  }
}

fs::path dummy_oni(const fs::path& dir, bool playable, int* frames) {
  const fs::path file = dir / (playable ? "dummy_cropping.oni" : "dummy.oni");
  (void)record_dummy(file, 8);
  const OniPatch p = inspect_oni(file, playable);
  if (frames != nullptr) *frames = p.data_records;
  return file;
}

TEST(Daemon, PlaysAnOniRecordingThroughOpenNi2) {
  TempDir dir;
  int frames = 0;
  const fs::path oni = dummy_oni(dir.path(), true, &frames);
  ASSERT_GE(frames, 6);
  DaemonOptions o = with_models(test_daemon(dir.path(), recordings().nobody));
  o.sensor = "oni:" + oni.string();
  Daemon d(o);
  ASSERT_TRUE(d.wait_ready(T(30))) << d.log();
  Client c(o.socket);
  const json st = c.call("status");
  ASSERT_TRUE(st.value("ok", false)) << st.dump();
  const json& s = st["sensor"];
  EXPECT_EQ(s["library"], "OpenNI2 OniFile") << s.dump();
  EXPECT_EQ(s["model"], "oni") << s.dump();
  EXPECT_EQ(s["serial"], oni.string()) << s.dump();
  EXPECT_EQ(s["encoding"], "millimetres") << s.dump();
  EXPECT_EQ(s["width"], kDummyW);
  EXPECT_EQ(s["height"], kDummyH);
  EXPECT_FALSE(s["live"].get<bool>());
  const long long u = c.call("user.add", {{"name", "Oni"}})["user_id"];
  (void)c.call("subscribe");
  for (int scan = 0; scan < 2; ++scan) {  // every scan plays the file from its first frame
    ASSERT_TRUE(c.call("scan.start", {{"user", u}}).value("ok", false)) << d.log();
    auto ev = c.event("scan", T(60));
    ASSERT_TRUE(ev.has_value()) << d.log();
    std::fprintf(stderr, "oni scan %d: %s\n", scan, ev->dump().c_str());
    EXPECT_NE((*ev)["outcome"], "stored") << ev->dump();  // the Dummy's pattern is no head
    EXPECT_EQ(ev->value("frames_read", -1), frames) << ev->dump();
    EXPECT_EQ(ev->value("frames_dropped", -1), 0) << ev->dump();
  }
  EXPECT_EQ(c.call("history", {{"user", u}})["scans"].size(), 0u);
  EXPECT_EQ(d.terminate(T(30)), 0) << d.log();
}

TEST(Daemon, RefusesAMissingOrUnplayableOniFileWithOneLine) {
  TempDir dir;
  const fs::path unplayable = dummy_oni(dir.path(), false, nullptr);
  for (const auto& [file, says] : {std::pair<fs::path, std::string>{dir.path() / "missing.oni", "missing.oni"},
                                   std::pair<fs::path, std::string>{unplayable, "no cropping property"}}) {
    DaemonOptions o = with_models(test_daemon(dir.path(), recordings().nobody));
    o.sensor = "oni:" + file.string();
    Daemon d(o);
    EXPECT_EQ(d.wait_exit(T(30)), 4) << d.log();  // a resource is missing or unusable
    const std::string log = d.log();
    const std::size_t at = log.find("sensor: sensor 'oni:");
    ASSERT_NE(at, std::string::npos) << log;
    const std::string line = log.substr(at, log.find('\n', at) - at);
    EXPECT_NE(line.find(says), std::string::npos) << line;
  }
}

TEST(Daemon, ScansFromALiveOpenNi2DeviceThroughTheRing) {
  TempDir dir;
  DaemonOptions o = with_models(test_daemon(dir.path(), recordings().nobody));
  o.sensor = "openni2:Dummy";
  o.settings.push_back("head_wait_s=1");
  o.settings.push_back("hotplug=off");
  Daemon d(o);
  ASSERT_TRUE(d.wait_ready(T(30))) << d.log();
  Client c(o.socket);
  const json st = c.call("status");
  const json& s = st["sensor"];
  EXPECT_EQ(s["library"], "OpenNI2") << s.dump();
  EXPECT_EQ(s["hotplug"], json({{"monitor", "off"}})) << s.dump();
  EXPECT_TRUE(s["live"].get<bool>());
  EXPECT_TRUE(s["available"].get<bool>()) << s.dump();
  EXPECT_EQ(s["encoding"], "millimetres");
  EXPECT_EQ(s["width"], kDummyW);
  EXPECT_FALSE(s["model"].get<std::string>().empty()) << s.dump();
  // The versions OpenNI2 gives (Debian 12 ships 2.2); firmware and driver: the Dummy's answer
  // or null, never absent.
  ASSERT_TRUE(s["library_version"].is_string()) << s.dump();
  EXPECT_EQ(s["library_version"].get<std::string>().rfind("2.2.", 0), 0u) << s.dump();
  EXPECT_TRUE(s["firmware"].is_string() || s["firmware"].is_null()) << s.dump();
  EXPECT_TRUE(s["driver_version"].is_string() || s["driver_version"].is_null()) << s.dump();
  std::fprintf(stderr, "openni2:Dummy versions: library %s, firmware %s, driver %s\n", s["library_version"].dump().c_str(),
               s["firmware"].dump().c_str(), s["driver_version"].dump().c_str());
  const long long u = c.call("user.add", {{"name", "Dee"}})["user_id"];
  (void)c.call("subscribe");
  ASSERT_TRUE(c.call("scan.start", {{"user", u}}).value("ok", false)) << d.log();
  auto ev = c.event("scan", T(60));
  ASSERT_TRUE(ev.has_value()) << d.log();
  std::fprintf(stderr, "openni2:Dummy scan: %s\n", ev->dump().c_str());
  // No head in the Dummy's pattern: the head wait (1 s) ends the scan, nothing stored; frames
  // came through the ring meanwhile (30 Hz: about 30).
  EXPECT_NE((*ev)["outcome"], "stored");
  EXPECT_GE(ev->value("frames_read", 0), 10) << ev->dump();
  EXPECT_GE(ev->value("frames_dropped", -1), 0) << ev->dump();
  EXPECT_EQ(d.terminate(T(30)), 0) << d.log();
}

// A real OpenNI2 device is plugged in. The DummyDevice does not count: OpenNI2 lists it once this
// process opened it by its URI (dummy_oni records from it), and the daemon is another process.
bool real_openni2_device() {
  auto devices = list_openni2_devices();
  if (!devices.ok()) return false;
  return std::any_of(devices->begin(), devices->end(), [](const OpenNi2DeviceInfo& d) { return d.uri != "Dummy"; });
}

TEST(Daemon, AnAbsentOpenNi2DeviceIsNoSensorAndTheDaemonServesOn) {
  ASSERT_TRUE(list_openni2_devices().ok());
  if (real_openni2_device()) GTEST_SKIP() << "a real OpenNI2 device is plugged in";
  TempDir dir;
  DaemonOptions o = with_models(test_daemon(dir.path(), recordings().nobody));
  o.sensor = "openni2";
  o.settings.push_back("leds=log");
  Daemon d(o);
  ASSERT_TRUE(d.wait_ready(T(30))) << d.log();
  Client c(o.socket);
  const json st = c.call("status");
  EXPECT_FALSE(st["sensor"]["available"].get<bool>()) << st.dump();
  EXPECT_NE(st["sensor"].value("last_error", std::string()).find("no device"), std::string::npos) << st.dump();
  EXPECT_EQ(st["sensor"]["width"], 640);  // assumed until a device is seen
  EXPECT_EQ(st["sensor"]["encoding"], "millimetres");
  EXPECT_EQ(st["leds"]["state"], "sensor_missing") << st.dump();
  const long long u = c.call("user.add", {{"name", "Ann"}})["user_id"];
  EXPECT_EQ(c.call("scan.start", {{"user", u}})["error"]["code"], "no_sensor");
  EXPECT_EQ(d.terminate(T(30)), 0) << d.log();
}

// sensor=auto (the default) through the real libraries: libfreenect's fakenect build stands in
// for a plugged-in Kinect (it lists one device, without a serial: fakenect has no
// freenect_list_device_attributes), OpenNI2's DummyDevice for an OpenNI2 device. What cannot be
// tested here: OpenNI2 lists no device on these machines (its DummyDevice is never listed, only
// opened by its URI, so auto takes it only as auto:Dummy), a Kinect with a real serial, and a
// device plugged in while the daemon runs (tests/daemon/sensor_auto_test.cpp drives the
// refusal of a device of the other kind in-process, where the Dummy can be made to be listed).
bool no_real_sensor() { return !real_openni2_device() && freenect_device_count() == 0; }

TEST(Daemon, AutoTakesTheKinectUnderFakenectAndStoresAScan) {
  TempDir dir;
  DaemonOptions o = fakenect_daemon(dir.path(), recordings().person_paced, 45);
  o.sensor = "auto";
  Daemon d(o);
  ASSERT_TRUE(d.wait_ready(T(30))) << d.log();
  Client c(o.socket);
  const json st = c.call("status");
  const json& s = st["sensor"];
  EXPECT_EQ(s["spec"], "auto");
  EXPECT_EQ(s["library"], "libfreenect") << s.dump();
  EXPECT_TRUE(s["available"].get<bool>()) << s.dump();
  EXPECT_EQ(s["encoding"], "kinect_disparity11") << s.dump();
  EXPECT_EQ(s["width"], 640);
  // libfreenect 0.5.7 tells no versions: null, not absent and not made up.
  for (const char* k : {"library_version", "firmware", "driver_version"}) EXPECT_TRUE(s.contains(k) && s[k].is_null()) << k << ": " << s.dump();
  const json& a = s["auto"];
  ASSERT_TRUE(a.is_object()) << s.dump();
  EXPECT_EQ(a["chosen"]["library"], "libfreenect") << a.dump();
  EXPECT_EQ(a["chosen"]["model"], "Kinect v1") << a.dump();
  EXPECT_EQ(a["chosen"]["index"], 0) << a.dump();
  ASSERT_GE(a["devices_seen"].get<int>(), 1) << a.dump();
  EXPECT_EQ(a["devices"][0]["library"], "libfreenect") << a.dump();
  EXPECT_EQ(a["devices"][0]["id"], "") << a.dump();  // fakenect gives no serial
  std::fprintf(stderr, "auto under fakenect: %s\n", s.dump().c_str());
  const long long u = c.call("user.add", {{"name", "Ava"}})["user_id"];
  (void)c.call("subscribe");
  ASSERT_TRUE(c.call("scan.start", {{"user", u}}).value("ok", false)) << d.log();
  auto ev = c.event("scan", T(120));
  ASSERT_TRUE(ev.has_value()) << d.log();
  if (std::string(FM_EMULATOR).empty()) {
    EXPECT_EQ((*ev)["outcome"], "stored") << ev->dump();
    EXPECT_EQ(c.call("history", {{"user", u}})["scans"].size(), 1u);
  }
  EXPECT_EQ(d.terminate(T(30)), 0) << d.log();
}

TEST(Daemon, AutoPrefersItsSerialAndFallsBackToTheFirstKinect) {
  TempDir dir;
  // auto:Dummy: the DummyDevice (OpenNI2, by URI) before fakenect's Kinect, which is still listed.
  {
    fs::create_directories(dir.path() / "a");
    DaemonOptions o = fakenect_daemon(dir.path() / "a", recordings().person_paced, 45);
    o.sensor = "auto:Dummy";
    Daemon d(o);
    ASSERT_TRUE(d.wait_ready(T(30))) << d.log();
    const json s = Client(o.socket).call("status")["sensor"];
    EXPECT_EQ(s["library"], "OpenNI2") << s.dump();
    EXPECT_TRUE(s["available"].get<bool>()) << s.dump();
    EXPECT_EQ(s["encoding"], "millimetres") << s.dump();
    EXPECT_EQ(s["width"], kDummyW);
    EXPECT_EQ(s["auto"]["preferred"], "Dummy");
    EXPECT_EQ(s["auto"]["chosen"]["library"], "OpenNI2") << s.dump();
    EXPECT_EQ(s["auto"]["chosen"]["id"], "Dummy") << s.dump();
    EXPECT_EQ(s["auto"]["chosen"]["model"], "Table Tennis") << s.dump();  // the DummyDevice's vendor
    ASSERT_GE(s["auto"]["devices"].size(), 1u) << s.dump();
    EXPECT_EQ(s["auto"]["devices"][0]["library"], "libfreenect") << s.dump();
    EXPECT_EQ(d.terminate(T(30)), 0) << d.log();
  }
  // A serial nobody has: the first Kinect.
  {
    fs::create_directories(dir.path() / "b");
    DaemonOptions o = fakenect_daemon(dir.path() / "b", recordings().person_paced, 45);
    o.sensor = "auto:NOSUCHSERIAL";
    Daemon d(o);
    ASSERT_TRUE(d.wait_ready(T(30))) << d.log();
    const json s = Client(o.socket).call("status")["sensor"];
    EXPECT_EQ(s["library"], "libfreenect") << s.dump();
    EXPECT_TRUE(s["available"].get<bool>()) << s.dump();
    EXPECT_EQ(s["auto"]["preferred"], "NOSUCHSERIAL");
    EXPECT_EQ(s["auto"]["chosen"]["library"], "libfreenect") << s.dump();
    EXPECT_EQ(d.terminate(T(30)), 0) << d.log();
  }
}

TEST(Daemon, AutoWithNothingPluggedInAssumesAKinectAndServesOn) {
  if (!no_real_sensor()) GTEST_SKIP() << "a real Kinect or OpenNI2 device is plugged in";
  TempDir dir;
  DaemonOptions o = with_models(test_daemon(dir.path(), recordings().nobody));
  o.sensor = "auto";
  o.settings.push_back("leds=log");
  Daemon d(o);
  ASSERT_TRUE(d.wait_ready(T(30))) << d.log();
  Client c(o.socket);
  const json st = c.call("status");
  const json& s = st["sensor"];
  EXPECT_FALSE(s["available"].get<bool>()) << s.dump();
  // OpenNI2's DummyDevice is not listed by enumerateDevices: auto without a SERIAL never takes it.
  EXPECT_EQ(s.value("last_error", std::string()), "auto: neither libfreenect nor OpenNI2 sees a device") << s.dump();
  EXPECT_EQ(s["encoding"], "kinect_disparity11");  // assumed until a device is taken
  EXPECT_EQ(s["width"], 640);
  EXPECT_TRUE(s["auto"]["chosen"].is_null()) << s.dump();
  EXPECT_EQ(s["auto"]["devices_seen"], 0);
  EXPECT_TRUE(s["auto"]["devices"].empty());
  EXPECT_EQ(st["leds"]["state"], "sensor_missing") << st.dump();
  const long long u = c.call("user.add", {{"name", "Ann"}})["user_id"];
  EXPECT_EQ(c.call("scan.start", {{"user", u}})["error"]["code"], "no_sensor");
  EXPECT_EQ(d.terminate(T(30)), 0) << d.log();
}

TEST(Daemon, AutoDummyWithoutAKinectScansFromTheOpenNi2Device) {
  if (!no_real_sensor()) GTEST_SKIP() << "a real Kinect or OpenNI2 device is plugged in";
  TempDir dir;
  DaemonOptions o = with_models(test_daemon(dir.path(), recordings().nobody));
  o.sensor = "auto:Dummy";
  o.settings.push_back("head_wait_s=1");
  Daemon d(o);
  ASSERT_TRUE(d.wait_ready(T(30))) << d.log();
  Client c(o.socket);
  const json s = c.call("status")["sensor"];
  EXPECT_EQ(s["library"], "OpenNI2") << s.dump();
  EXPECT_TRUE(s["available"].get<bool>()) << s.dump();
  EXPECT_EQ(s["auto"]["chosen"]["id"], "Dummy") << s.dump();
  EXPECT_EQ(s["auto"]["devices_seen"], 0) << s.dump();  // listed by neither library: tried by its URI
  const long long u = c.call("user.add", {{"name", "Dee"}})["user_id"];
  (void)c.call("subscribe");
  ASSERT_TRUE(c.call("scan.start", {{"user", u}}).value("ok", false)) << d.log();
  auto ev = c.event("scan", T(60));
  ASSERT_TRUE(ev.has_value()) << d.log();
  EXPECT_NE((*ev)["outcome"], "stored");  // the Dummy's pattern is no head
  EXPECT_GE(ev->value("frames_read", 0), 10) << ev->dump();
  EXPECT_EQ(d.terminate(T(30)), 0) << d.log();
}

// The status LEDs through the real daemon. The log backend (leds=log) writes one line per state
// shown, "leds: NAME (meaning)", into the daemon's log: the state sequence a person would see,
// read back here. The blinking itself (which LED is lit when) is the pure controller's, tested
// on the fake in tests/drivers/leds; the daemon's part is to show the right state at the right
// time and to run the controller's timer, which is what ends an outcome's hold: the idle after
// done below appears only through the LED timerfd.
std::vector<std::string> led_states(const std::string& log) {
  std::vector<std::string> out;
  for (std::size_t at = log.find("leds: "); at != std::string::npos; at = log.find("leds: ", at + 1)) {
    const std::size_t start = at + 6, end = log.find(" (", start);
    if (end == std::string::npos || end - start > 32) continue;
    const std::string name = log.substr(start, end - start);
    if (parse_led_state(name)) out.push_back(name);
  }
  return out;
}

bool wait_for_log(const Daemon& d, const std::function<bool(const std::string&)>& done, double timeout_s) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < end) {
    if (done(d.log())) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return done(d.log());
}

std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : " ") + x;
  return s;
}

TEST(Daemon, TheLedsShowEveryStateOfAWholeReplayedScan) {
  TempDir dir;
  // The folder of recordings: 1-person (a scan stored), then 2-nobody (no face: scan again; its
  // replay ends after 10 frames). The harness's head wait (5 s), not 1 s: the person's scan must
  // find the head on the wall clock, which a loaded machine under ASan did not within 1 s.
  DaemonOptions o = with_models(test_daemon(dir.path(), recordings().root));
  o.settings.push_back("leds=log");
  Daemon d(o);
  ASSERT_TRUE(d.wait_ready(T(30))) << d.log();
  Client c(o.socket);
  const long long u = c.call("user.add", {{"name", "Lux"}})["user_id"];
  (void)c.call("subscribe");
  ASSERT_TRUE(c.call("scan.start", {{"user", u}}).value("ok", false));
  auto first = c.event("scan", T(120));
  ASSERT_TRUE(first.has_value()) << d.log();
  ASSERT_EQ((*first)["outcome"], "stored") << first->dump();
  // done holds for its time, then idle again (through the LED timer).
  const double done_hold_s = led_look(LedState::kDone).hold_ms / 1000.0;
  ASSERT_TRUE(wait_for_log(d, [](const std::string& l) { auto s = led_states(l); return !s.empty() && s.back() == "idle" && s.size() > 2; },
                           T(done_hold_s + 5)))
      << d.log();
  const std::vector<std::string> scan1 = led_states(d.log());
  std::fprintf(stderr, "LED states, a stored scan: %s\n", joined(scan1).c_str());
  // idle, waiting_for_face, scanning (with any hints the pose stage gave), processing, done, idle.
  ASSERT_GE(scan1.size(), 6u) << joined(scan1);
  EXPECT_EQ(scan1[0], "idle");
  EXPECT_EQ(scan1[1], "waiting_for_face");
  EXPECT_EQ(scan1[2], "scanning");
  const std::size_t n = scan1.size();
  EXPECT_EQ(scan1[n - 3], "processing");
  EXPECT_EQ(scan1[n - 2], "done");
  EXPECT_EQ(scan1[n - 1], "idle");
  for (std::size_t i = 3; i + 3 < n; ++i) {
    const std::string& h = scan1[i];
    EXPECT_TRUE(h == "scanning" || h == "hold_still" || h == "too_far" || h == "too_close" || h == "face_not_in_view")
        << i << ": " << h << " in " << joined(scan1);
  }
  // The head at 0.8 m turning in view: no distance hint (0.6-1.0 m).
  for (const auto& h : scan1) EXPECT_TRUE(h != "too_far" && h != "too_close") << joined(scan1);

  ASSERT_TRUE(c.call("scan.start", {{"user", u}}).value("ok", false));
  auto second = c.event("scan", T(60));
  ASSERT_TRUE(second.has_value()) << d.log();
  EXPECT_NE((*second)["outcome"], "stored") << second->dump();
  const double nt_hold_s = led_look(LedState::kNotTrusted).hold_ms / 1000.0;
  ASSERT_TRUE(wait_for_log(d, [&](const std::string& l) { return led_states(l).size() >= n + 4; }, T(nt_hold_s + 5))) << d.log();
  const std::vector<std::string> all = led_states(d.log());
  const std::vector<std::string> scan2(all.begin() + static_cast<std::ptrdiff_t>(n), all.end());
  std::fprintf(stderr, "LED states, nobody in view: %s\n", joined(scan2).c_str());
  EXPECT_EQ(joined(scan2), "waiting_for_face processing not_trusted idle");
  const json st = c.call("status");
  EXPECT_EQ(st["leds"]["backend"], "log") << st.dump();
  EXPECT_EQ(st["leds"]["state"], "idle") << st.dump();
  EXPECT_FALSE(st["leds"].contains("degraded"));
  EXPECT_EQ(d.terminate(T(30)), 0) << d.log();
}

// The pose stage's hints: the same head turning at 1.15 m, beyond the far limit (1.0 m, plus
// the 3 cm hysteresis), shows too_far once it held for the hint's settle time.
TEST(Daemon, TheLedsSayTooFarForAHeadBeyondTheFarLimit) {
  TempDir dir;
  auto head = tools::load_head(person_head());
  ASSERT_TRUE(head.ok());
  tools::SimulationSpec spec = person_spec();
  spec.acq.distance_m = 1.15;
  const fs::path far = dir.path() / "far";
  ASSERT_TRUE(tools::write_simulated_recording(*head, spec, far).ok());
  DaemonOptions o = with_models(test_daemon(dir.path(), far));
  o.settings.push_back("leds=log");
  o.settings.push_back("head_wait_s=2");
  const json ev = scan_once(o, "Far");
  const std::vector<std::string> states = led_states(ev.value("daemon_log", std::string()));
  std::fprintf(stderr, "LED states, a head at 1.15 m: %s (outcome %s)\n", joined(states).c_str(),
               ev.value("outcome", std::string("?")).c_str());
  ASSERT_GE(states.size(), 3u) << ev.dump();
  EXPECT_EQ(states[1], "waiting_for_face");
  const auto scanning = std::find(states.begin(), states.end(), "scanning");
  ASSERT_NE(scanning, states.end()) << joined(states) << ": no frame fused at 1.15 m";
  EXPECT_NE(std::find(scanning, states.end(), "too_far"), states.end()) << joined(states);
  EXPECT_EQ(std::find(states.begin(), states.end(), "too_close"), states.end()) << joined(states);
}

// No GPIO chip on these machines (nor gpio-sim): gpiod on a chip that does not exist is the
// degraded mode, the daemon running on without LEDs and saying so.
TEST(Daemon, GpiodOnAChipThatDoesNotExistRunsOnWithoutLeds) {
  TempDir dir;
  DaemonOptions o = with_models(test_daemon(dir.path(), recordings().nobody));
  o.settings.push_back("leds=gpiod");
  o.settings.push_back("led_chip=gpiochip97");
  o.settings.push_back("head_wait_s=1");
  Daemon d(o);
  ASSERT_TRUE(d.wait_ready(T(30))) << d.log();
  Client c(o.socket);
  const json st = c.call("status");
  ASSERT_TRUE(st.value("ok", false)) << st.dump();
  EXPECT_EQ(st["leds"]["backend"], "none") << st.dump();
  const std::string why = st["leds"].value("degraded", std::string());
  EXPECT_NE(why.find("gpiochip97"), std::string::npos) << st.dump();
  EXPECT_EQ(why.find('\n'), std::string::npos);
  const std::string log = d.log();
  const std::size_t at = log.find("gpiochip97");
  ASSERT_NE(at, std::string::npos) << log;
  const std::string line = log.substr(at, log.find('\n', at) - at);
  EXPECT_NE(line.find("(leds = gpiod); degraded, running without LEDs"), std::string::npos) << line;
  const long long u = c.call("user.add", {{"name", "Gil"}})["user_id"];
  (void)c.call("subscribe");
  ASSERT_TRUE(c.call("scan.start", {{"user", u}}).value("ok", false));  // it scans on
  EXPECT_TRUE(c.event("scan", T(60)).has_value()) << d.log();
  EXPECT_EQ(d.terminate(T(30)), 0) << d.log();
}

// A notify receiver that never reads (its queue full after a datagram or two) must not stall
// the loop: sd_notify messages are sent without blocking and dropped when they do not fit.
TEST(Daemon, ANotifyReceiverThatDoesNotReadCannotStallTheLoop) {
  TempDir dir;
  const fs::path sink = dir.path() / "deaf.sock";
  const int fd = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  int tiny = 1;  // the kernel rounds it up to its minimum
  ASSERT_EQ(::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &tiny, sizeof tiny), 0);
  sockaddr_un sa{};
  sa.sun_family = AF_UNIX;
  std::strncpy(sa.sun_path, sink.c_str(), sizeof sa.sun_path - 1);
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&sa), sizeof sa), 0);
  DaemonOptions o = with_models(test_daemon(dir.path(), recordings().nobody));
  o.env["NOTIFY_SOCKET"] = sink.string();
  Daemon d(o);
  ASSERT_TRUE(d.wait_ready(T(30))) << d.log();
  Client c(o.socket);
  const long long u = c.call("user.add", {{"name", "Di"}})["user_id"];
  ASSERT_TRUE(c.call("subscribe").value("ok", false));
  // Each scan changes the state (and STATUS=) three or four times; the kernel queues at most
  // net.unix.max_dgram_qlen (10 by default) datagrams for a receiver, so 8 scans overflow it.
  for (int k = 0; k < 8; ++k) {
    ASSERT_TRUE(c.call("scan.start", {{"user", u}}).value("ok", false));
    ASSERT_TRUE(c.event("scan", T(30)).has_value()) << d.log();
  }
  EXPECT_TRUE(c.call("status", json::object(), T(5)).value("ok", false));
  EXPECT_EQ(d.terminate(T(30)), 0);
  ::close(fd);
}

}  // namespace
}  // namespace fm::test
