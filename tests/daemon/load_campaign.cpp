// The load and hostile-client campaign (issue 20, section 4): the real facemorphd on a replayed
// sensor running scans back to back while
//   - N clients (threads, one connection each) send status and history requests without pause,
//     each latency measured, and split by whether the daemon was processing a scan then;
//   - hostile clients come and go: one sends a byte a second and never a newline, one sends 10 MB
//     without a newline, one starts a request and goes silent, one sends and never reads;
//   - then M connect/disconnect cycles, the daemon's open descriptors and resident memory
//     counted before and after.
// Checked: every request of the well-behaved clients answered (no error, no lost reply), each
// hostile client disconnected by the daemon's caps and timeouts, no descriptor gained and the
// resident memory bounded after the cycles. Printed: requests, p50/p99/max latency (all, and
// during processing), the hostile clients' fates, descriptors and memory.
//
//   fm_load_campaign [--clients N] [--scans S] [--connects M] [--latency-goal-ms L] [--set key=value]...
// --set passes a daemon setting (facemorphd.conf's keys), e.g. --set worker_nice=0 to compare.
// With --latency-goal-ms the p99 during processing must also be within L (the long run's goal,
// `make load-campaign`; make test runs a short form without it: no wall-clock limit in a test).
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "daemon_harness.h"
#include "tools/percentile.h"

namespace fm::test {
namespace {

using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

double since(Clock::time_point t0, Clock::time_point t) { return std::chrono::duration<double>(t - t0).count(); }

int open_fds(pid_t pid) {
  int n = 0;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator("/proc/" + std::to_string(pid) + "/fd", ec)) {
    (void)e;
    ++n;
  }
  return ec ? -1 : n;
}

long rss_kib(pid_t pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(f, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::atol(line.c_str() + 6);
  }
  return -1;
}

// Waits until the daemon closes `fd` (reads and discards what it sends); seconds waited, or -1.
double wait_closed(int fd, double timeout_s) {
  const auto t0 = Clock::now();
  char buf[4096];
  while (since(t0, Clock::now()) < timeout_s) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 100) <= 0) continue;
    const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
    if (n == 0 || (n < 0 && errno != EINTR && errno != EAGAIN)) return since(t0, Clock::now());
  }
  return -1;
}

using tools::percentile;

struct Sample {
  double at_s, latency_ms;
};

int run(int clients, int scans, int connects, double latency_goal_ms, const std::vector<std::string>& settings) {
  TempDir dir;
  int failures = 0;
  auto fail = [&](const std::string& what) {
    ++failures;
    std::printf("FAIL: %s\n", what.c_str());
    std::fflush(stdout);
  };
  DaemonOptions o = test_daemon(dir.path(), recordings().person);
  std::erase(o.settings, kTestWorkerNice);  // the latencies are the product's: its default worker_nice
  o.settings.push_back(std::string("shape_model=") + FM_SHAPE_MODEL_FILE);
  o.settings.push_back(std::string("pose_model=") + FM_FACE_MODEL_FILE);
  o.settings.push_back("client_request_timeout_s=3");
  o.settings.push_back("client_output_limit_bytes=65536");
  for (const std::string& s : settings) o.settings.push_back(s);
  NotifyListener notify(dir.path() / "notify.sock");
  Daemon d(o, &notify);
  if (!d.wait_ready(T(60))) {
    std::printf("FAIL: the daemon did not start: %s\n", d.log().c_str());
    return 1;
  }
  Client admin(o.socket);
  std::vector<long long> users;
  for (int i = 0; i < 5; ++i) users.push_back(admin.call("user.add", {{"name", "load" + std::to_string(i)}})["user_id"]);

  // The well-behaved clients.
  const auto t0 = Clock::now();
  std::atomic<bool> stop{false};
  std::vector<std::vector<Sample>> samples(static_cast<std::size_t>(clients));
  std::atomic<int> lost{0}, errors{0}, refused{0};
  std::vector<std::thread> threads;
  for (int k = 0; k < clients; ++k) {
    threads.emplace_back([&, k] {
      Client c(o.socket);
      if (!c.connected()) {
        ++refused;
        return;
      }
      std::vector<Sample>& mine = samples[static_cast<std::size_t>(k)];
      mine.reserve(100000);
      for (int i = 0; !stop.load(); ++i) {
        const auto a = Clock::now();
        const json r = i % 2 == 0 ? c.call("status", json::object(), T(30))
                                  : c.call("history", {{"user", users[static_cast<std::size_t>((k + i) % 5)]}}, T(30));
        const auto b = Clock::now();
        if (r.contains("no_reply")) {
          ++lost;
          return;
        }
        if (!r.value("ok", false)) {
          if (r["error"].value("code", std::string()) == "busy") ++refused;
          else ++errors;
          if (errors.load() == 1) std::printf("first error reply: %s\n", r.dump().c_str());
        }
        mine.push_back({since(t0, a), std::chrono::duration<double, std::milli>(b - a).count()});
      }
    });
  }

  // The hostile clients, while the load runs.
  std::vector<std::string> fates;
  std::mutex fates_m;
  const auto fate = [&](const std::string& f) {
    std::lock_guard<std::mutex> l(fates_m);
    fates.push_back(f);
  };
  std::thread hostile([&] {
    {  // a byte a second, never a newline: closed by client_request_timeout_s (3 s here)
      Client h(o.socket);
      const int fd = h.fd();
      const auto a = Clock::now();
      bool closed = false;
      for (int i = 0; i < 12 && !closed; ++i) {
        if (::send(fd, "{", 1, MSG_NOSIGNAL) != 1) closed = true;
        pollfd p{fd, POLLIN, 0};
        if (::poll(&p, 1, 1000) > 0) {
          char buf[512];
          if (::recv(fd, buf, sizeof buf, 0) <= 0) closed = true;
        }
      }
      const double s = since(a, Clock::now());
      if (!closed) fail("the one-byte-a-second client was not disconnected within 12 s");
      fate("one byte a second, no newline: disconnected after " + std::to_string(s).substr(0, 4) + " s");
    }
    {  // 10 MB without a newline: too_large at 64 KiB, closed
      Client h(o.socket);
      const int fd = h.fd();
      const std::string chunk(1 << 20, 'x');
      std::size_t sent = 0;
      for (int i = 0; i < 10; ++i) {
        const ssize_t n = ::send(fd, chunk.data(), chunk.size(), MSG_NOSIGNAL);
        if (n <= 0) break;
        sent += static_cast<std::size_t>(n);
      }
      const double s = wait_closed(fd, T(10));
      if (s < 0) fail("the 10 MB client was not disconnected");
      fate("10 MB without a newline: disconnected after " + std::to_string(sent >> 10) + " KiB sent");
    }
    {  // starts a request and goes silent
      Client h(o.socket);
      const int fd = h.fd();
      h.send_raw("{\"v\":1,");
      const double s = wait_closed(fd, T(10));
      if (s < 0) fail("the silent half-request was not disconnected");
      fate("half a request, then silence: disconnected after " + std::to_string(s).substr(0, 4) + " s");
    }
    {  // sends requests and never reads: closed when 64 KiB of replies wait for it
      Client h(o.socket);
      const int fd = h.fd();
      std::string many;
      for (int i = 0; i < 4000; ++i) many += "{\"v\":1,\"op\":\"status\"}\n";
      for (int i = 0; i < 50; ++i) {
        if (::send(fd, many.data(), many.size(), MSG_NOSIGNAL | MSG_DONTWAIT) <= 0) break;
      }
      const double s = wait_closed(fd, T(10));
      if (s < 0) fail("the client that never reads was not disconnected");
      fate("sends and never reads: disconnected");
    }
  });

  // Scans back to back; the processing intervals from the state events.
  Client scanner(o.socket);
  (void)scanner.call("subscribe");
  std::vector<std::pair<double, double>> processing;
  int stored = 0;
  for (int s = 0; s < scans; ++s) {
    const json r = scanner.call("scan.start", {{"user", users[static_cast<std::size_t>(s % 5)]}});
    if (!r.value("ok", false)) {
      fail("scan.start: " + r.dump());
      break;
    }
    double began = -1;
    for (;;) {
      auto e = scanner.next(T(120));
      if (!e) {
        fail("no scan event: " + d.log());
        break;
      }
      const std::string ev = e->value("event", std::string());
      if (ev == "state") {
        const double now = since(t0, Clock::now());
        if ((*e)["state"] == "processing") began = now;
        else if (began >= 0) processing.emplace_back(began, now), began = -1;
      }
      if (ev == "scan") {
        if (began >= 0) processing.emplace_back(began, since(t0, Clock::now()));
        stored += (*e)["outcome"] == "stored" ? 1 : 0;
        break;
      }
    }
  }
  hostile.join();
  stop = true;
  for (std::thread& t : threads) t.join();

  std::vector<double> all, during;
  for (const auto& v : samples) {
    for (const Sample& s : v) {
      all.push_back(s.latency_ms);
      for (const auto& [a, b] : processing) {
        if (s.at_s >= a && s.at_s <= b) {
          during.push_back(s.latency_ms);
          break;
        }
      }
    }
  }
  if (lost.load() > 0) fail(std::to_string(lost.load()) + " clients lost a reply");
  if (errors.load() > 0) fail(std::to_string(errors.load()) + " requests got an error reply");
  if (refused.load() > 0) fail(std::to_string(refused.load()) + " clients or requests refused as busy");
  if (stored != scans) fail(std::to_string(stored) + " of " + std::to_string(scans) + " scans stored");
  const double p99_during = percentile(during, 0.99);
  std::printf("%d clients, %d scans (%d stored), %zu requests answered (%zu while processing)\n", clients, scans, stored,
              all.size(), during.size());
  std::printf("latency ms: all p50 %.2f p99 %.2f max %.2f; while processing p50 %.2f p99 %.2f max %.2f\n",
              percentile(all, 0.5), percentile(all, 0.99), percentile(all, 1.0), percentile(during, 0.5), p99_during,
              percentile(during, 1.0));
  double processing_s = 0;
  for (const auto& [a, b] : processing) processing_s += b - a;
  std::printf("processing: %.2f s per scan under this load (mean of %zu)\n",
              processing.empty() ? 0.0 : processing_s / static_cast<double>(processing.size()), processing.size());
  for (const std::string& f : fates) std::printf("hostile: %s\n", f.c_str());
  if (latency_goal_ms > 0 && p99_during > latency_goal_ms) {
    fail("p99 while processing " + std::to_string(p99_during) + " ms > goal " + std::to_string(latency_goal_ms) + " ms");
  }

  // Connect/disconnect cycles: no descriptor and no memory kept.
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const int fds_before = open_fds(d.pid());
  const long rss_before = rss_kib(d.pid());
  for (int i = 0; i < connects; ++i) {
    Client c(o.socket);
    if (!c.connected()) {
      fail("connect " + std::to_string(i) + " refused");
      break;
    }
    if (i % 10 == 0 && !c.call("status", json::object(), T(10)).value("ok", false)) fail("status on connect " + std::to_string(i));
  }
  Client last(o.socket);  // the daemon has seen every close before it answers this
  (void)last.call("status");
  const int fds_after = open_fds(d.pid()) - 1;  // `last` itself
  const long rss_after = rss_kib(d.pid());
  std::printf("%d connect/disconnect cycles: daemon descriptors %d -> %d, VmRSS %ld -> %ld KiB\n", connects, fds_before,
              fds_after, rss_before, rss_after);
  if (fds_after != fds_before) fail("the daemon's descriptors changed over the cycles");
  // A leak of 100 bytes per connection would show as 1 MiB over 10 000 cycles. Under ASan the
  // freed memory sits in its quarantine (RSS grows by design): there LeakSanitizer is the check.
#ifndef FM_SANITIZED
  const long rss_bound_kib = std::max(1024L, static_cast<long>(connects) / 10);
  if (rss_after - rss_before > rss_bound_kib) fail("VmRSS grew by " + std::to_string(rss_after - rss_before) + " KiB");
#else
  std::printf("VmRSS growth not checked under ASan (its quarantine keeps freed memory); LeakSanitizer checks at exit\n");
#endif
  if (d.terminate(T(60)) != 0) fail("the daemon did not stop cleanly: " + d.log());
  std::printf("%s\n", failures == 0 ? "load campaign: ok" : "load campaign: FAILED");
  return failures == 0 ? 0 : 1;
}

}  // namespace
}  // namespace fm::test

int main(int argc, char** argv) {
  int clients = 50, scans = 3, connects = 10000;
  double goal = 0;
  std::vector<std::string> settings;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--clients" && i + 1 < argc) clients = std::atoi(argv[++i]);
    else if (a == "--scans" && i + 1 < argc) scans = std::atoi(argv[++i]);
    else if (a == "--connects" && i + 1 < argc) connects = std::atoi(argv[++i]);
    else if (a == "--latency-goal-ms" && i + 1 < argc) goal = std::atof(argv[++i]);
    else if (a == "--set" && i + 1 < argc) settings.emplace_back(argv[++i]);
    else {
      std::fprintf(stderr, "usage: fm_load_campaign [--clients N] [--scans S] [--connects M] [--latency-goal-ms L] [--set key=value]...\n");
      return 2;
    }
  }
  if (clients < 1 || clients > 60 || scans < 1 || connects < 0) {
    std::fprintf(stderr, "fm_load_campaign: 1 <= clients <= 60 (the daemon's default max_clients is 64), scans >= 1\n");
    return 2;
  }
  return fm::test::run(clients, scans, connects, goal, settings);
}
