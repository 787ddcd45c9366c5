// Test harness for facemorphd end to end: the real binary (under the cross emulator when there
// is one), a real Unix socket, a real NOTIFY_SOCKET datagram listener, real SQLite files in a
// temporary state directory, and recordings written by the simulator.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "tests/support/temp_dir.h"
#include "tools/head_options.h"
#include "tools/pipeline_steps.h"

namespace fm::test {

namespace fs = std::filesystem;

// The recordings the tests replay, made once per test process:
//   root/1-person  a generated head turning +-40 deg in 50 frames (the protocol, 3x faster)
//   root/2-nobody  10 frames of a wall and nobody
//   nobody_long    45 frames of nobody (1.5 s at 30 Hz: for the head-wait timeout)
//   person_paced   1-person's frames, time-stamped kPacedFrameHz apart (fakenect paces by them)
// The frame rate of person_paced: slow enough that the pipeline keeps up with libfreenect's
// fakenect replay without dropping a frame. 10 Hz gives it 100 ms a frame (a host build needs
// about 20); the sanitizer build runs the pipeline 3-5x slower and drops at 10 Hz (27 of 50
// measured), so it gets 3 Hz.
#ifdef FM_SANITIZED
inline constexpr double kPacedFrameHz = 3.0;
#else
inline constexpr double kPacedFrameHz = 10.0;
#endif

struct Recordings {
  fs::path root, person, nobody, nobody_long, person_paced;
};
const Recordings& recordings();

// recordings().person's head and acquisition (50 frames, the protocol's turn), for a test that
// needs the same person in another form (millimetres, farther away).
tools::HeadChoice person_head();
tools::SimulationSpec person_spec();

// A datagram socket bound at a path, collecting sd_notify messages.
class NotifyListener {
 public:
  explicit NotifyListener(const fs::path& path);
  ~NotifyListener();
  const fs::path& path() const { return path_; }
  // Waits until a datagram holds `assignment` ("READY=1"); every message seen is kept.
  bool wait_for(const std::string& assignment, double timeout_s);
  const std::vector<std::string>& messages() const { return messages_; }
  bool seen(const std::string& assignment) const;
  void clear() { messages_.clear(); }  // a new daemon process starts

 private:
  void drain(double timeout_s);
  fs::path path_;
  int fd_ = -1;
  std::vector<std::string> messages_;
};

struct DaemonOptions {
  fs::path state_dir, socket;
  std::string sensor;
  std::vector<std::string> settings;  // "-o key=value" each
  std::map<std::string, std::string> env;
};

// facemorphd as a child process. stderr goes to state_dir/../daemon-N.log.
class Daemon {
 public:
  explicit Daemon(const DaemonOptions& o, NotifyListener* notify = nullptr);
  ~Daemon();  // SIGKILL if still running
  Daemon(const Daemon&) = delete;
  Daemon& operator=(const Daemon&) = delete;
  pid_t pid() const { return pid_; }
  // Waits for READY=1 (needs a NotifyListener) or for the socket to accept.
  bool wait_ready(double timeout_s);
  // SIGTERM, then the exit status (-1 if killed by a signal or timed out).
  int terminate(double timeout_s);
  // The exit status of a daemon that stops by itself.
  int wait_exit(double timeout_s);
  std::string log() const;

 private:
  pid_t pid_ = -1;
  fs::path socket_, log_;
  NotifyListener* notify_;
  std::optional<int> status_;
};

// A protocol client over the real socket.
class Client {
 public:
  explicit Client(const fs::path& socket);
  ~Client();
  Client(const Client&) = delete;
  Client& operator=(const Client&) = delete;
  bool connected() const { return fd_ >= 0; }
  int fd() const { return fd_; }
  void send_raw(const std::string& bytes);
  // The next line (reply or event), nullopt on timeout or when the daemon closed.
  std::optional<nlohmann::json> next(double timeout_s = 60.0);
  // Sends {"v":1,"id":N,"op":op,...params} and returns its reply (events in between are kept).
  nlohmann::json call(const std::string& op, const nlohmann::json& params = nlohmann::json::object(), double timeout_s = 60.0);
  // The next event named `name` (kept ones first).
  std::optional<nlohmann::json> event(const std::string& name, double timeout_s);
  bool closed_by_peer(double timeout_s);

 private:
  int fd_ = -1;
  int next_id_ = 0;
  std::string buf_;
  std::vector<nlohmann::json> events_;
};

// The default options of a test daemon: the recordings' sensor, replay as fast as the pipeline
// takes frames, no group lookup (numeric groups that nobody has), and the scan worker at the
// loop's priority (worker_nice=0; the default 5 gives a niced worker about a tenth of a core
// beside three ordinary processes, and on a loaded machine an ASan scan's processing then
// outlasted its test's wait and a paced replay lost frames: the tests check what the daemon
// does, TheScanWorkerRunsBelowTheSocketsLoop its priorities).
DaemonOptions test_daemon(const fs::path& dir, const fs::path& sensor_dir);
// That setting of test_daemon()'s, for the tests that erase it to run the daemon's default.
inline const std::string kTestWorkerNice = "worker_nice=0";

double test_timeout_scale();  // 1 on the host, more under an emulator (slower)
inline double T(double seconds) { return seconds * test_timeout_scale(); }  // a timeout, scaled

// The whole content of a file ("" if it cannot be read).
std::string file_bytes(const fs::path& p);

}  // namespace fm::test
