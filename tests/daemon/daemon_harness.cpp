#include "daemon_harness.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <thread>

#include "algo/core/camera.h"
#include "drivers/depth/fakenect_recording.h"
#include "tools/head_options.h"
#include "tools/pipeline_steps.h"

namespace fm::test {
namespace {

using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : s) {
    if (c == sep) {
      if (!cur.empty()) out.push_back(cur);
      cur.clear();
    } else {
      cur.push_back(c);
    }
  }
  if (!cur.empty()) out.push_back(cur);
  return out;
}

bool fill_sockaddr(const fs::path& p, sockaddr_un& sa) {
  sa = sockaddr_un{};
  sa.sun_family = AF_UNIX;
  const std::string s = p.string();
  if (s.size() >= sizeof sa.sun_path) return false;
  std::memcpy(sa.sun_path, s.data(), s.size());
  return true;
}

void write_nobody(const fs::path& dir, int frames) {
  RecordingSidecar sc;
  auto w = FakenectWriter::create(dir, sc);
  if (!w) std::abort();
  const auto wall = static_cast<std::uint16_t>(std::lround(kinect_metres_to_raw(1.6)));
  std::vector<std::uint16_t> raw(static_cast<std::size_t>(sc.intrinsics.width * sc.intrinsics.height), wall);
  for (int i = 0; i < frames; ++i) {
    if (!w->write_depth(raw, i / 30.0, static_cast<std::uint32_t>(i) * 2000000u)) std::abort();
  }
  if (!w->finish()) std::abort();
}

// A copy of a recording's depth frames (hard links) with the time stamps of `fps`.
void retime(const fs::path& src, const fs::path& dst, double fps) {
  fs::create_directories(dst);
  std::ifstream in(src / "INDEX.txt");
  std::string line, index;
  int i = 0;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] != 'd') continue;
    char name[96];
    std::snprintf(name, sizeof name, "d-%f-%u.pgm", i / fps, static_cast<unsigned>(i) * 2000000u);
    fs::create_hard_link(src / line, dst / name);
    index += std::string(name) + "\n";
    ++i;
  }
  fs::copy_file(src / "facemorph.json", dst / "facemorph.json");
  std::ofstream(dst / "INDEX.txt") << index;
}

}  // namespace

std::string file_bytes(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

tools::HeadChoice person_head() {
  tools::HeadChoice c;
  c.subject_seed = 4;
  c.sex = "f";
  c.fat = 0.5;
  return c;
}

tools::SimulationSpec person_spec() {
  tools::SimulationSpec spec;
  spec.acq.frames = 50;  // the whole left-right turn, three times faster than the 150-frame protocol
  spec.acq.seed = 3;
  return spec;
}

const Recordings& recordings() {
  static TempDir dir("fm-daemon-test");
  static const Recordings r = [] {
    Recordings out;
    out.root = dir.path() / "recordings";
    out.person = out.root / "1-person";  // a folder is replayed in name order, one per scan
    out.nobody = out.root / "2-nobody";
    out.nobody_long = dir.path() / "nobody_long";
    out.person_paced = dir.path() / "person_paced";
    fs::create_directories(out.root);
    auto head = tools::load_head(person_head());
    if (!head) std::abort();
    if (!tools::write_simulated_recording(*head, person_spec(), out.person)) std::abort();
    retime(out.person, out.person_paced, kPacedFrameHz);
    write_nobody(out.nobody, 10);
    write_nobody(out.nobody_long, 45);
    return out;
  }();
  return r;
}

NotifyListener::NotifyListener(const fs::path& path) : path_(path) {
  fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  sockaddr_un sa{};
  if (!fill_sockaddr(path, sa) || ::bind(fd_, reinterpret_cast<sockaddr*>(&sa), sizeof sa) != 0) std::abort();
}

NotifyListener::~NotifyListener() {
  if (fd_ >= 0) ::close(fd_);
}

void NotifyListener::drain(double timeout_s) {
  pollfd p{fd_, POLLIN, 0};
  if (::poll(&p, 1, static_cast<int>(timeout_s * 1000)) <= 0) return;
  char buf[4096];
  for (;;) {
    const ssize_t n = ::recv(fd_, buf, sizeof buf, MSG_DONTWAIT);
    if (n <= 0) return;
    messages_.emplace_back(buf, static_cast<std::size_t>(n));
  }
}

bool NotifyListener::seen(const std::string& assignment) const {
  for (const std::string& m : messages_) {
    for (const std::string& line : split(m, '\n')) {
      if (line == assignment) return true;
    }
  }
  return false;
}

bool NotifyListener::wait_for(const std::string& assignment, double timeout_s) {
  const auto end = Clock::now() + std::chrono::duration<double>(timeout_s);
  while (!seen(assignment)) {
    const double left = std::chrono::duration<double>(end - Clock::now()).count();
    if (left <= 0) return false;
    drain(std::min(left, 0.2));
  }
  return true;
}

double test_timeout_scale() { return std::string(FM_EMULATOR).empty() ? 1.0 : 30.0; }

Daemon::Daemon(const DaemonOptions& o, NotifyListener* notify) : socket_(o.socket), notify_(notify) {
  static int counter = 0;
  log_ = o.state_dir.parent_path() / ("daemon-" + std::to_string(++counter) + ".log");
  std::vector<std::string> args = split(FM_EMULATOR, '|');
  // Under qemu-user the guest's environment comes from -E options too: a variable the test sets
  // for the daemon is passed that way (LD_LIBRARY_PATH joined to the emulator's own).
  if (!args.empty()) {
    for (const auto& [k, v] : o.env) {
      bool merged = false;
      for (std::size_t i = 0; i + 1 < args.size(); ++i) {
        if (args[i] == "-E" && args[i + 1].rfind(k + "=", 0) == 0) {
          args[i + 1] = k + "=" + v + ":" + args[i + 1].substr(k.size() + 1);
          merged = true;
        }
      }
      if (!merged) {
        args.push_back("-E");
        args.push_back(k + "=" + v);
      }
    }
  }
  args.push_back(FM_FACEMORPHD);
  const fs::path empty_conf = o.state_dir.parent_path() / "empty.conf";
  { std::ofstream(empty_conf) << ""; }
  for (const std::string& a : {std::string("--config"), empty_conf.string(), std::string("--sensor"), o.sensor,
                               std::string("--state-dir"), o.state_dir.string(), std::string("--socket"), o.socket.string()}) {
    args.push_back(a);
  }
  for (const std::string& s : o.settings) {
    args.push_back("-o");
    args.push_back(s);
  }
  std::map<std::string, std::string> env = o.env;
  if (notify != nullptr) {
    env["NOTIFY_SOCKET"] = notify->path().string();
    notify->clear();
  }
  pid_ = ::fork();
  if (pid_ == 0) {
    const int logfd = ::open(log_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (logfd >= 0) ::dup2(logfd, 2);
    for (const auto& [k, v] : env) ::setenv(k.c_str(), v.c_str(), 1);
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    ::execv(argv[0], argv.data());
    std::fprintf(stderr, "exec %s: %s\n", argv[0], std::strerror(errno));
    ::_exit(127);
  }
}

Daemon::~Daemon() {
  if (pid_ > 0 && !status_) {
    ::kill(pid_, SIGKILL);
    int st = 0;
    ::waitpid(pid_, &st, 0);
  }
}

bool Daemon::wait_ready(double timeout_s) {
  if (notify_ != nullptr) return notify_->wait_for("READY=1", timeout_s);
  const auto end = Clock::now() + std::chrono::duration<double>(timeout_s);
  while (Clock::now() < end) {
    Client c(socket_);
    if (c.connected()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return false;
}

int Daemon::wait_exit(double timeout_s) {
  if (status_) return *status_;
  const auto end = Clock::now() + std::chrono::duration<double>(timeout_s);
  for (;;) {
    int st = 0;
    const pid_t r = ::waitpid(pid_, &st, WNOHANG);
    if (r == pid_) {
      status_ = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
      return *status_;
    }
    if (Clock::now() > end) return -1;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

int Daemon::terminate(double timeout_s) {
  if (!status_) ::kill(pid_, SIGTERM);
  return wait_exit(timeout_s);
}

std::string Daemon::log() const {
  std::ifstream f(log_);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

Client::Client(const fs::path& socket) {
  fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_un sa{};
  if (!fill_sockaddr(socket, sa) || ::connect(fd_, reinterpret_cast<sockaddr*>(&sa), sizeof sa) != 0) {
    ::close(fd_);
    fd_ = -1;
  }
}

Client::~Client() {
  if (fd_ >= 0) ::close(fd_);
}

void Client::send_raw(const std::string& bytes) {
  std::size_t off = 0;
  while (fd_ >= 0 && off < bytes.size()) {
    const ssize_t n = ::send(fd_, bytes.data() + off, bytes.size() - off, MSG_NOSIGNAL);
    if (n <= 0) return;
    off += static_cast<std::size_t>(n);
  }
}

std::optional<json> Client::next(double timeout_s) {
  const auto end = Clock::now() + std::chrono::duration<double>(timeout_s);
  for (;;) {
    const std::size_t nl = buf_.find('\n');
    if (nl != std::string::npos) {
      const std::string line = buf_.substr(0, nl);
      buf_.erase(0, nl + 1);
      json j = json::parse(line, nullptr, false);
      if (j.is_discarded()) return json{{"unparsable", line}};
      return j;
    }
    const double left = std::chrono::duration<double>(end - Clock::now()).count();
    if (fd_ < 0 || left <= 0) return std::nullopt;
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(left * 1000) + 1) <= 0) continue;
    char tmp[65536];
    const ssize_t n = ::recv(fd_, tmp, sizeof tmp, 0);
    if (n <= 0) return std::nullopt;
    buf_.append(tmp, static_cast<std::size_t>(n));
  }
}

json Client::call(const std::string& op, const json& params, double timeout_s) {
  const int id = ++next_id_;
  json req = params;
  req["v"] = 1;
  req["id"] = id;
  req["op"] = op;
  send_raw(req.dump() + "\n");
  for (;;) {
    auto m = next(timeout_s);
    if (!m) return json{{"no_reply", true}};
    if (m->contains("event")) {
      events_.push_back(*m);
      continue;
    }
    if (m->value("id", json()) == json(id)) return *m;
  }
}

std::optional<json> Client::event(const std::string& name, double timeout_s) {
  for (auto it = events_.begin(); it != events_.end(); ++it) {
    if (it->value("event", std::string()) == name) {
      json e = *it;
      events_.erase(it);
      return e;
    }
  }
  const auto end = Clock::now() + std::chrono::duration<double>(timeout_s);
  for (;;) {
    const double left = std::chrono::duration<double>(end - Clock::now()).count();
    if (left <= 0) return std::nullopt;
    auto m = next(left);
    if (!m) return std::nullopt;
    if (m->value("event", std::string()) == name) return m;
    if (m->contains("event")) events_.push_back(*m);
  }
}

bool Client::closed_by_peer(double timeout_s) {
  const auto end = Clock::now() + std::chrono::duration<double>(timeout_s);
  while (Clock::now() < end) {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, 50) <= 0) continue;
    char tmp[65536];
    const ssize_t n = ::recv(fd_, tmp, sizeof tmp, 0);
    if (n == 0 || (n < 0 && errno == ECONNRESET)) return true;
  }
  return false;
}

DaemonOptions test_daemon(const fs::path& dir, const fs::path& sensor_dir) {
  DaemonOptions o;
  o.state_dir = dir / "state";
  o.socket = dir / "facemorphd.sock";
  o.sensor = "replay:" + sensor_dir.string();
  o.settings = {"replay_rate_hz=0", "user_group=4242", "admin_group=4343", "socket_group=", "head_wait_s=5", kTestWorkerNice};
  return o;
}

}  // namespace fm::test
