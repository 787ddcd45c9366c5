// facemorphd: the appliance daemon (issue 15). A thin composition (STYLE G14): configuration,
// then the parts in dependency order (log, signals, models, store, sensor, socket, worker,
// service), READY=1, the event loop; the scope tears them down in reverse.
//
// Exit status: 0 stopped by SIGTERM/SIGINT; 1 internal error; 2 bad configuration or command
// line; 3 the database is corrupt or of a newer schema (the file is kept untouched, the daemon
// refuses to start); 4 a resource is missing or unusable (models, sensor, state directory,
// socket path in use by a running daemon).
#include <fcntl.h>
#include <grp.h>
#include <malloc.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "daemon/config.h"
#include "daemon/event_loop.h"
#include "daemon/log.h"
#include "daemon/sd_notify.h"
#include "daemon/sensor.h"
#include "daemon/service.h"
#include "daemon/worker.h"
#include "scan/model_files.h"
#include "storage/files/atomic_write.h"
#include "storage/measurement_store.h"
#include "storage/sha256.h"

#ifndef FM_VERSION
#define FM_VERSION "unknown"
#endif

namespace fm::daemon {
namespace {

constexpr int kExitInternal = 1, kExitConfig = 2, kExitCorrupt = 3, kExitResource = 4;

struct StartupError {
  int status;
};

// Startup failures: log one line and leave with the documented status.
template <typename T>
T must(Result<T> r, int status, const char* what) {
  if (!r) {
    log(LogLevel::kError, "%s: %s", what, r.error().message.c_str());
    throw StartupError{status};
  }
  return std::move(*r);
}
void must(Status s, int status, const char* what) {
  if (!s) {
    log(LogLevel::kError, "%s: %s", what, s.error().message.c_str());
    throw StartupError{status};
  }
}

LogLevel parse_level(const std::string& s) {
  if (s == "error") return LogLevel::kError;
  if (s == "warning") return LogLevel::kWarning;
  if (s == "notice") return LogLevel::kNotice;
  if (s == "debug") return LogLevel::kDebug;
  return LogLevel::kInfo;
}

gid_t resolve_group(const std::string& name, const char* key) {
  if (name.empty()) return static_cast<gid_t>(-1);
  char* end = nullptr;
  const unsigned long v = std::strtoul(name.c_str(), &end, 10);
  if (end != name.c_str() && *end == '\0') return static_cast<gid_t>(v);
  group gr{};
  group* res = nullptr;
  std::vector<char> buf(16384);
  if (::getgrnam_r(name.c_str(), &gr, buf.data(), buf.size(), &res) == 0 && res != nullptr) return res->gr_gid;
  log(LogLevel::kWarning, "%s: there is no group '%s' (nobody is granted that role)", key, name.c_str());
  return static_cast<gid_t>(-1);
}

std::string file_sha256(const std::string& path) {
  auto bytes = read_file_limited(path, std::uintmax_t{256} << 20);
  return bytes ? storage::sha256_hex(*bytes) : std::string();
}

// The listening socket: from socket activation, else bound here (a stale file is replaced; a
// live daemon on the path is an error).
Result<int> open_listen_socket(const DaemonConfig& cfg, bool& created) {
  created = false;
  if (const std::vector<int> fds = listen_fds_from_environment(); !fds.empty()) {
    const int flags = ::fcntl(fds[0], F_GETFL);
    (void)::fcntl(fds[0], F_SETFL, flags | O_NONBLOCK);
    for (std::size_t i = 1; i < fds.size(); ++i) ::close(fds[i]);
    log(LogLevel::kInfo, "listening on the socket passed by systemd (fd %d)", fds[0]);
    return fds[0];
  }
  sockaddr_un sa{};
  sa.sun_family = AF_UNIX;
  if (cfg.socket.size() >= sizeof sa.sun_path) return make_error(ErrorCode::kInvalidArgument, "socket path too long: " + cfg.socket);
  std::memcpy(sa.sun_path, cfg.socket.data(), cfg.socket.size());
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) return make_error(ErrorCode::kIo, std::string("socket: ") + std::strerror(errno));
  struct stat st{};
  if (::lstat(cfg.socket.c_str(), &st) == 0) {
    if (!S_ISSOCK(st.st_mode)) {
      ::close(fd);
      return make_error(ErrorCode::kInvalidArgument, cfg.socket + " exists and is not a socket");
    }
    const int probe = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    const bool live = probe >= 0 && ::connect(probe, reinterpret_cast<const sockaddr*>(&sa), sizeof sa) == 0;
    if (probe >= 0) ::close(probe);
    if (live) {
      ::close(fd);
      return make_error(ErrorCode::kInvalidArgument, "another daemon is listening on " + cfg.socket);
    }
    ::unlink(cfg.socket.c_str());
  }
  const mode_t old = ::umask(0177);  // the file is created 0600, then opened up to socket_mode
  const int b = ::bind(fd, reinterpret_cast<const sockaddr*>(&sa), sizeof sa);
  ::umask(old);
  if (b != 0 || ::listen(fd, 64) != 0) {
    const std::string msg = std::string("bind/listen ") + cfg.socket + ": " + std::strerror(errno);
    ::close(fd);
    return make_error(ErrorCode::kIo, msg);
  }
  if (!cfg.socket_group.empty()) {
    // Under the unit (Group=facemorph) the file already has the group: no chown, which the
    // unit's system call filter (~@privileged) refuses.
    const gid_t g = resolve_group(cfg.socket_group, "socket_group");
    struct stat made{};
    const bool has_group = ::stat(cfg.socket.c_str(), &made) == 0 && made.st_gid == g;
    if (g != static_cast<gid_t>(-1) && !has_group && ::chown(cfg.socket.c_str(), static_cast<uid_t>(-1), g) != 0) {
      log(LogLevel::kWarning, "chown %s to group %s: %s", cfg.socket.c_str(), cfg.socket_group.c_str(), std::strerror(errno));
    }
  }
  if (::chmod(cfg.socket.c_str(), static_cast<mode_t>(cfg.socket_mode)) != 0) {
    log(LogLevel::kWarning, "chmod %s: %s", cfg.socket.c_str(), std::strerror(errno));
  }
  log(LogLevel::kInfo, "listening on %s", cfg.socket.c_str());
  created = true;
  return fd;
}

scan::ScanConfig scan_config(const DaemonConfig& cfg, const SensorInfo& sensor) {
  scan::ScanConfig sc;
  sc.intrinsics = sensor.intrinsics;
  sc.encoding = sensor.encoding;
  sc.head_finder = cfg.head_finder == "roi" ? scan::HeadFinder::kRoi : scan::HeadFinder::kPose;
  // Every frame a scan may see: the head wait at the sensor's 30 Hz, then the turn.
  sc.max_frames = static_cast<int>(std::ceil(cfg.head_wait_s * 30.0)) + cfg.scan_frames + 30;
  sc.measure.geodesic = cfg.geodesic == "dijkstra" ? GeodesicMethod::kDijkstra : GeodesicMethod::kExact;
  if (cfg.lambda_nose > 0) sc.measure.lambda_nose = cfg.lambda_nose;
  if (cfg.lambda_chin > 0) sc.measure.lambda_chin = cfg.lambda_chin;
  return sc;
}

int run(const DaemonConfig& cfg) {
  configure_log(LogConfig{parse_level(cfg.log_level)});
  // Fixed memory over months of scans: a scan's largest post-capture temporaries (the closed
  // mesh's topology in trim, for one) are mapped and unmapped whole (a fixed mmap threshold
  // turns off glibc's raising of it, which would keep them in the heap, fragmenting); the
  // worker's malloc_trim(0) after each scan hands the heap's free pages back.
  // 2 MiB, not 256 KiB: the many per-face and per-vertex arrays of 0.25-2 MB
  // (trim's labels and densities, the face's topology, the fit's) are then reused from the heap
  // within a scan instead of being mapped and faulted in afresh, each page at about 14 us on
  // the development VM (docs/speed.md: after the last frame 797 -> 684 ms, VmHWM 93.2 -> 93.1 MB,
  // RSS after the first / last of 30 scans 65728 / 65768 KiB).
  (void)::mallopt(M_MMAP_THRESHOLD, 2 * 1024 * 1024);
  auto signals = must(SignalFd::create(), kExitInternal, "signals");  // before any thread
  const Notifier notifier = Notifier::from_environment();
  log(LogLevel::kInfo, "facemorphd %s starting: sensor %s, state %s", FM_VERSION, cfg.sensor.c_str(), cfg.state_dir.c_str());

  ServiceInfo info;
  info.version = FM_VERSION;
  auto shape = must(scan::load_shape_model(cfg.shape_model), kExitResource, "shape model");
  info.shape_model_path = shape.path;
  info.shape_model_sha256 = file_sha256(shape.path);
  std::optional<scan::LoadedFaceModel> face;
  if (cfg.head_finder == "pose") {
    face = must(scan::load_face_model(cfg.pose_model), kExitResource, "pose model");
    info.pose_model_path = face->path;
    info.pose_model_sha256 = file_sha256(face->path);
  }

  storage::StoreConfig store_cfg;
  store_cfg.state_dir = cfg.state_dir;
  storage::OpenReport report;
  auto opened = storage::MeasurementStore::open(store_cfg, &report);
  if (!opened) {
    const ErrorCode code = opened.error().code;
    const bool corrupt = code == ErrorCode::kCorrupt || code == ErrorCode::kUnsupported;
    log(LogLevel::kError, "database: %s%s", opened.error().message.c_str(),
        corrupt ? " (the file is kept as it is; restore a backup or move it away to start afresh)" : "");
    return corrupt ? kExitCorrupt : kExitResource;
  }
  if (report.orphans_removed > 0) log(LogLevel::kNotice, "removed %d orphan file(s) of an interrupted scan", report.orphans_removed);
  auto worker_store = must(storage::MeasurementStore::open(store_cfg), kExitResource, "database (worker)");

  auto sensor = must(SensorManager::open(cfg.sensor, cfg.intrinsics), kExitResource, "sensor");
  if (sensor.info().intrinsics_source == "defaults") {
    log(LogLevel::kNotice, "the sensor's recording has no facemorph.json: Kinect v1 default intrinsics (set intrinsics = FILE for a calibrated sensor)");
  }
  bool own_socket = false;  // bound here (not passed by systemd): removed at exit
  const int listen_fd = must(open_listen_socket(cfg, own_socket), kExitResource, "socket");

  ServiceIdentity id;
  id.user_gid = resolve_group(cfg.user_group, "user_group");
  id.admin_gid = resolve_group(cfg.admin_group, "admin_group");
  id.daemon_uid = ::getuid();

  {  // the scan parts; their scope ends (worker joined) before "stopped" is logged
    const Intrinsics& intr = sensor.info().intrinsics;
    FrameRing ring(cfg.frame_ring, static_cast<std::size_t>(intr.width) * static_cast<std::size_t>(intr.height));
    auto wake = must(EventFd::create(), kExitInternal, "eventfd");
    scan::ScanModels models{&shape.model, face ? &face->model : nullptr};
    Worker worker(WorkerConfig{cfg.scan_frames, cfg.worker_nice}, scan_config(cfg, sensor.info()), models, std::move(*opened), ring, wake);
    worker.start();

    auto loop = must(EventLoop::create(), kExitInternal, "event loop");
    // The LEDs; a backend that cannot start (no such chip, line busy, no permission) leaves
    // the daemon running without them, degraded (said in the log and in status).
    OpenedLeds leds = open_status_leds(cfg.leds, [](std::string_view line) {
      log(LogLevel::kInfo, "%.*s", static_cast<int>(line.size()), line.data());
    });
    Service service(cfg, id, info, loop, std::move(worker_store), std::move(sensor), std::move(leds), worker, ring, wake,
                    notifier, listen_fd);
    must(service.attach(watchdog_usec_from_environment()), kExitInternal, "event loop");
    must(loop.add(signals.fd(), 0x001 /* EPOLLIN */,
                  [&](std::uint32_t) {
                    while (const int sig = signals.read_signal()) {
                      if (sig == SIGHUP) {
                        log(LogLevel::kNotice, "SIGHUP: nothing to reload; restart the service to apply a new configuration");
                        continue;
                      }
                      log(LogLevel::kInfo, "signal %d: stopping", sig);
                      service.shutdown();
                    }
                  }),
         kExitInternal, "event loop");
    notifier.notify("READY=1\nSTATUS=idle");
    const MemoryUse mem = memory_use();
    log(LogLevel::kInfo, "ready (VmRSS %lld KiB)", static_cast<long long>(mem.rss_kib));
    must(loop.run(), kExitInternal, "event loop");
    if (!cfg.profile_json.empty()) {
      if (auto s = write_file_atomic(cfg.profile_json, service.profile().dump(2) + "\n"); !s) {
        log(LogLevel::kWarning, "profile: %s", s.error().message.c_str());
      }
    }
  }
  if (own_socket) ::unlink(cfg.socket.c_str());
  log(LogLevel::kInfo, "stopped");
  return 0;
}

}  // namespace
}  // namespace fm::daemon

int main(int argc, char** argv) {
  using namespace fm::daemon;
  CLI::App app{"facemorphd: the facemorph appliance daemon (scan, store, answer over a Unix socket)"};
  std::string config_path = kDefaultConfigPath, sensor, state_dir, socket;
  std::vector<std::string> overrides;
  bool foreground = false, check = false;
  auto* config_opt = app.add_option("--config", config_path, "configuration file")->capture_default_str();
  app.add_option("--sensor", sensor, "replay:DIR | oni:FILE | freenect[:SERIAL] | openni2[:URI] | auto[:SERIAL] (overrides the file)");
  app.add_option("--state-dir", state_dir, "database, meshes and backups (overrides the file)");
  app.add_option("--socket", socket, "Unix socket path (overrides the file)");
  app.add_option("-o,--set", overrides, "KEY=VALUE: any configuration key (overrides the file)");
  app.add_flag("--foreground", foreground, "accepted for scripts; the daemon never forks (systemd Type=notify)");
  app.add_flag("--check-config", check, "print the effective configuration and exit");
  app.set_version_flag("--version", FM_VERSION);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::Success& e) {  // --version
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "<3>facemorphd: %s (see --help)\n", e.what());
    return 2;
  }
  (void)foreground;
  DaemonConfig cfg;
  auto fail = [](const fm::Error& e) {
    std::fprintf(stderr, "<3>facemorphd: %s\n", e.message.c_str());
    return 2;
  };
  if (auto s = load_config_file(config_path, config_opt->count() > 0, cfg); !s) return fail(s.error());
  if (!sensor.empty()) {
    if (auto s = apply_setting(cfg, "sensor", sensor); !s) return fail(s.error());
  }
  if (!state_dir.empty()) {
    if (auto s = apply_setting(cfg, "state_dir", state_dir); !s) return fail(s.error());
  }
  if (!socket.empty()) {
    if (auto s = apply_setting(cfg, "socket", socket); !s) return fail(s.error());
  }
  for (const std::string& o : overrides) {
    const std::size_t eq = o.find('=');
    if (eq == std::string::npos) return fail(fm::make_error(fm::ErrorCode::kInvalidArgument, "-o " + o + ": expected KEY=VALUE"));
    if (auto s = apply_setting(cfg, o.substr(0, eq), o.substr(eq + 1)); !s) return fail(s.error());
  }
  if (check) {
    for (const std::string& k : config_keys()) std::printf("%s = %s\n", k.c_str(), config_value(cfg, k).c_str());
    return 0;
  }
  try {
    return run(cfg);
  } catch (const StartupError& e) {
    return e.status;
  } catch (const std::exception& e) {
    log(LogLevel::kError, "internal error: %s", e.what());
    return 1;
  }
}
