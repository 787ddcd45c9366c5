// fm_bench_daemon: the appliance's memory and latency figures (issue 15), measured on the real
// facemorphd over its socket:
//   - VmRSS after the first and after the last of N scans, and VmHWM (the peak), from `status`;
//   - the scan latency after the last frame (the daemon's after_last_frame_ms, capture complete
//     -> stored), per scan;
//   - the socket's latency while a scan is being processed: a second client sends `status`
//     every 10 ms and times each round trip;
//   - frames dropped (with --rate 30 the replay is paced like the sensor).
// Usage: fm_bench_daemon [--scans N] [--rate HZ] [--recording DIR] [--json]
// Default: 20 scans of the harness's 50-frame person recording, as fast as the pipeline takes
// frames. Run it under `taskset -c 1` to give the daemon one core.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "../daemon/daemon_harness.h"

namespace {

using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

double pct(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}

}  // namespace

int main(int argc, char** argv) {
  int scans = 20;
  double rate = 0;
  std::string recording;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--scans" && i + 1 < argc) {
      scans = std::max(1, std::atoi(argv[++i]));
    } else if (a == "--rate" && i + 1 < argc) {
      rate = std::atof(argv[++i]);
    } else if (a == "--recording" && i + 1 < argc) {
      recording = argv[++i];
    } else if (a != "--json") {
      std::fprintf(stderr, "usage: fm_bench_daemon [--scans N] [--rate HZ] [--recording DIR]\n");
      return 2;
    }
  }
  using namespace fm::test;
  TempDir dir;
  DaemonOptions o = test_daemon(dir.path(), recording.empty() ? recordings().person : fs::path(recording));
  o.settings.push_back("replay_rate_hz=" + std::to_string(rate));
  o.settings.push_back(std::string("shape_model=") + FM_SHAPE_MODEL_FILE);
  o.settings.push_back(std::string("pose_model=") + FM_FACE_MODEL_FILE);
  Daemon d(o);
  if (!d.wait_ready(60)) {
    std::fprintf(stderr, "the daemon did not start:\n%s", d.log().c_str());
    return 1;
  }
  Client c(o.socket), probe(o.socket);
  const long long user = c.call("user.add", {{"name", "bench"}})["user_id"];
  (void)c.call("subscribe");
  const long long rss_start = probe.call("status")["memory"]["vm_rss_kib"];
  std::vector<double> after_ms, status_ms;
  std::vector<long long> rss_after;
  long long dropped = 0;
  int stored = 0;
  for (int k = 0; k < scans; ++k) {
    const json r = c.call("scan.start", {{"user", user}});
    if (!r.value("ok", false)) {
      std::fprintf(stderr, "scan.start: %s\n", r.dump().c_str());
      return 1;
    }
    // Probe the socket while the scan runs and is processed.
    std::atomic<bool> done{false};
    std::vector<double> lat;
    std::thread prober([&] {
      bool processing = false;
      while (!done.load()) {
        const auto t0 = Clock::now();
        const json s = probe.call("status", json::object(), 30);
        const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
        processing = s.value("state", std::string()) == "processing";
        if (processing) lat.push_back(ms);
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
    });
    auto ev = c.event("scan", 120);
    done = true;
    prober.join();
    if (!ev) {
      std::fprintf(stderr, "no scan result for scan %d (%s):\n%s", k + 1, r.dump().c_str(), d.log().c_str());
      return 1;
    }
    stored += (*ev)["outcome"] == "stored";
    after_ms.push_back((*ev).value("after_last_frame_ms", 0.0));
    dropped += (*ev).value("frames_dropped", 0LL);
    status_ms.insert(status_ms.end(), lat.begin(), lat.end());
    rss_after.push_back(probe.call("status")["memory"]["vm_rss_kib"]);
  }
  const json st = probe.call("status");
  json out;
  out["scans"] = scans;
  out["stored"] = stored;
  out["replay_rate_hz"] = rate;
  out["frames_dropped"] = dropped;
  out["vm_rss_kib"] = {{"ready", rss_start}, {"after_first_scan", rss_after.front()}, {"after_last_scan", rss_after.back()},
                       {"growth_first_to_last", rss_after.back() - rss_after.front()}};
  out["vm_hwm_kib"] = st["memory"]["vm_hwm_kib"];
  out["after_last_frame_ms"] = {{"median", pct(after_ms, 0.5)}, {"p95", pct(after_ms, 0.95)}, {"max", pct(after_ms, 1.0)}};
  out["status_latency_while_processing_ms"] = {
      {"samples", status_ms.size()}, {"median", pct(status_ms, 0.5)}, {"p95", pct(status_ms, 0.95)}, {"max", pct(status_ms, 1.0)}};
  std::printf("%s\n", out.dump(2).c_str());
  return d.terminate(60) == 0 ? 0 : 1;
}
