// facemorphctl: the command-line client of facemorphd (issue 15, point 4), over the daemon's
// Unix socket and its protocol (daemon/protocol.h, shared with the daemon).
//
//   facemorphctl [--socket PATH] [--json] status | users | add-user NAME | scan USER [--wait]
//                | history USER [--csv] | add-reference USER KIND VALUE UNIT | delete-user USER
//                | get-scan ID | backup | watch
// USER is a user id or a display name. The socket: --socket, else $FACEMORPH_SOCKET, else
// /run/facemorph/facemorphd.sock. Exit status: 0 ok; 2 bad input or refused by the daemon;
// 3 the scan failed (not stored: refused, timeout, cancelled, sensor lost); 4 the daemon is
// unreachable (or the connection was lost or timed out).
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "daemon/protocol.h"

namespace {

using json = nlohmann::json;
using fm::proto::Op;

constexpr int kOk = 0, kBadInput = 2, kScanFailed = 3, kUnreachable = 4;
constexpr const char* kDefaultSocket = "/run/facemorph/facemorphd.sock";

struct Exit {
  int status;
};

[[noreturn]] void die(int status, const std::string& msg) {
  std::fprintf(stderr, "facemorphctl: %s\n", msg.c_str());
  throw Exit{status};
}

class Connection {
 public:
  explicit Connection(const std::string& path) {
    fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_un sa{};
    sa.sun_family = AF_UNIX;
    if (path.size() >= sizeof sa.sun_path) die(kBadInput, "socket path too long: " + path);
    std::memcpy(sa.sun_path, path.data(), path.size());
    if (fd_ < 0 || ::connect(fd_, reinterpret_cast<const sockaddr*>(&sa), sizeof sa) != 0) {
      die(kUnreachable, "cannot reach facemorphd at " + path + ": " + std::strerror(errno));
    }
  }
  ~Connection() {
    if (fd_ >= 0) ::close(fd_);
  }
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  void send_line(const std::string& line) {
    std::size_t off = 0;
    while (off < line.size()) {
      const ssize_t n = ::send(fd_, line.data() + off, line.size() - off, MSG_NOSIGNAL);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) die(kUnreachable, std::string("lost the connection to facemorphd: ") + std::strerror(errno));
      off += static_cast<std::size_t>(n);
    }
  }
  // The next line, waiting up to timeout_s.
  fm::proto::Message read_message(double timeout_s) {
    for (;;) {
      const std::size_t nl = buf_.find('\n');
      if (nl != std::string::npos) {
        const std::string line = buf_.substr(0, nl);
        buf_.erase(0, nl + 1);
        auto m = fm::proto::parse_message(line);
        if (!m) die(kUnreachable, m.error().message);
        return std::move(*m);
      }
      pollfd p{fd_, POLLIN, 0};
      const int r = ::poll(&p, 1, static_cast<int>(timeout_s * 1000.0));
      if (r == 0) die(kUnreachable, "facemorphd did not answer in time");
      if (r < 0 && errno == EINTR) continue;
      char tmp[65536];
      const ssize_t n = ::recv(fd_, tmp, sizeof tmp, 0);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) die(kUnreachable, "facemorphd closed the connection");
      buf_.append(tmp, static_cast<std::size_t>(n));
    }
  }
  // A request and its reply (events that arrive in between are skipped).
  fm::proto::Message call(Op op, const json& params, double timeout_s = 30.0) {
    const int id = ++next_id_;
    send_line(fm::proto::request_line(id, op, params));
    for (;;) {
      fm::proto::Message m = read_message(timeout_s);
      if (!m.is_event && m.id == json(id)) return m;
    }
  }

 private:
  int fd_ = -1;
  int next_id_ = 0;
  std::string buf_;
};

json user_ref(const std::string& s) {
  if (!s.empty() && s.find_first_not_of("0123456789") == std::string::npos && s.size() < 19) return std::stoll(s);
  return s;
}

// An error reply ends the command: exit 2, the daemon's message on stderr.
fm::proto::Message ok_or_die(fm::proto::Message m) {
  if (!m.ok) die(kBadInput, m.error_message + " (" + m.error_code + ")");
  return m;
}

void print_json(const json& j) { std::printf("%s\n", j.dump(2, ' ', false, json::error_handler_t::replace).c_str()); }

std::string date_of(const json& scan) { return scan.value("time", std::string("?")); }

double num(const json& j, const char* key) {
  const auto it = j.find(key);
  return it != j.end() && it->is_number() ? it->get<double>() : std::nan("");
}

void print_scan_table(const json& scan) {
  std::printf("scan %lld of user %lld at %s: %s\n", scan.value("id", 0LL), scan.value("user_id", 0LL), date_of(scan).c_str(),
              scan.value("outcome", std::string("?")).c_str());
  if (scan.contains("reason")) std::printf("  reason: %s\n", scan["reason"].get<std::string>().c_str());
  if (!scan.contains("d_eye_mm")) return;
  std::printf("  D_eye     %8.2f mm\n", num(scan, "d_eye_mm"));
  std::printf("  Morpho_E  %8.2f mm    %7.4f x D_eye\n", num(scan, "morpho_e_mm"), num(scan, "morpho_e"));
  std::printf("  Morpho_G  %8.2f mm    %7.4f x D_eye\n", num(scan, "morpho_g_mm"), num(scan, "morpho_g"));
  std::printf("  Annuli    %8.1f mm2   %7.4f x D_eye^2\n", num(scan, "annuli_mm2"), num(scan, "annuli"));
  std::printf("  AB        %8.2f mm    %7.4f x D_eye\n", num(scan, "ab_mm"), num(scan, "ab"));
}

// Whether a stored scan's AB is trusted (issue 14: an AB whose path does not pass below the
// chin is stored, flagged in its quality, and must not read like the other three).
bool ab_trusted(const json& s) {
  const json q = s.value("quality", json::object());
  return !q.is_object() || q.value("ab_trusted", true);
}

void print_history(const json& reply, bool csv) {
  const json& scans = reply["scans"];
  if (csv) {
    std::printf("scan_id,time,outcome,d_eye_mm,morpho_e_mm,morpho_g_mm,annuli_mm2,ab_mm,morpho_e,morpho_g,annuli,ab,lambda_nose,lambda_chin,ab_trusted\n");
    for (const json& s : scans) {
      std::printf("%lld,%s,%s", s.value("id", 0LL), date_of(s).c_str(), s.value("outcome", std::string()).c_str());
      for (const char* k : {"d_eye_mm", "morpho_e_mm", "morpho_g_mm", "annuli_mm2", "ab_mm", "morpho_e", "morpho_g", "annuli", "ab"}) {
        const double v = num(s, k);
        if (std::isnan(v)) {
          std::printf(",");
        } else {
          std::printf(",%.6g", v);
        }
      }
      const json params = s.value("params", json::object());
      std::printf(",%s,%s,%s\n", params.contains("lambda_nose") ? params["lambda_nose"].dump().c_str() : "",
                  params.contains("lambda_chin") ? params["lambda_chin"].dump().c_str() : "",
                  s.contains("morpho_e") ? (ab_trusted(s) ? "1" : "0") : "");
    }
    return;
  }
  const json& u = reply["user"];
  std::printf("history of %s (user %lld): %zu scan(s)\n", u.value("name", std::string("?")).c_str(), u.value("id", 0LL), scans.size());
  std::printf("  %-20s %8s %9s %9s %9s %9s   %s\n", "time", "D_eye mm", "Morpho_E", "Morpho_G", "Annuli", "AB", "change since the first scan");
  const json* first = nullptr;
  int untrusted_ab = 0;
  for (const json& s : scans) {
    if (!s.contains("morpho_e")) {
      std::printf("  %-20s %s%s%s\n", date_of(s).c_str(), s.value("outcome", std::string("?")).c_str(), s.contains("reason") ? ": " : "",
                  s.value("reason", std::string()).c_str());
      continue;
    }
    const bool ab_ok = ab_trusted(s);
    untrusted_ab += ab_ok ? 0 : 1;
    std::printf("  %-20s %8.2f %9.4f %9.4f %9.4f %9.4f%s", date_of(s).c_str(), num(s, "d_eye_mm"), num(s, "morpho_e"), num(s, "morpho_g"),
                num(s, "annuli"), num(s, "ab"), ab_ok ? " " : "*");
    if (first == nullptr) {
      first = &s;
      std::printf("   (first)\n");
    } else {
      const auto pct = [&](const char* k) { return 100.0 * (num(s, k) / num(*first, k) - 1.0); };
      std::printf("   E %+5.1f %%  G %+5.1f %%  Annuli %+5.1f %%  AB %+5.1f %%\n", pct("morpho_e"), pct("morpho_g"), pct("annuli"), pct("ab"));
    }
  }
  if (untrusted_ab > 0) {
    std::printf("  * AB not trusted on %d scan(s): its path does not pass below the chin (quality.ab_reason)\n", untrusted_ab);
  }
  const json& refs = reply["references"];
  if (!refs.empty()) {
    std::printf("reference values:\n");
    for (const json& r : refs) {
      std::printf("  %-20s %-7s %g %s\n", r.value("time", std::string()).c_str(), r.value("kind", std::string()).c_str(),
                  r.value("value", 0.0), r.value("unit", std::string()).c_str());
    }
  }
}

int wait_for_scan(Connection& conn, long long attempt, double timeout_s, bool as_json) {
  const std::time_t deadline = std::time(nullptr) + static_cast<std::time_t>(timeout_s);
  for (;;) {
    const double left = static_cast<double>(deadline - std::time(nullptr));
    if (left <= 0) die(kUnreachable, "the scan did not finish in time");
    fm::proto::Message m = conn.read_message(left);
    if (!m.is_event || m.event != "scan" || m.body.value("attempt", -1LL) != attempt) continue;
    const std::string outcome = m.body.value("outcome", std::string());
    if (outcome == "stored" && m.body.contains("scan")) {
      if (as_json) {
        print_json(m.body["scan"]);
      } else {
        print_scan_table(m.body["scan"]);
      }
      return kOk;
    }
    if (as_json) print_json(m.body);
    die(kScanFailed, "scan " + outcome + (m.body.contains("reason") ? ": " + m.body["reason"].get<std::string>() : std::string()));
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"facemorphctl: talk to facemorphd (status, users, scans, history)"};
  std::string socket_path;
  if (const char* env = std::getenv("FACEMORPH_SOCKET"); env != nullptr && *env != '\0') {
    socket_path = env;
  } else {
    socket_path = kDefaultSocket;
  }
  bool as_json = false;
  app.add_option("--socket", socket_path, "the daemon's socket (default: $FACEMORPH_SOCKET, then /run/facemorph/facemorphd.sock)");
  app.add_flag("--json", as_json, "print the daemon's JSON");
  app.require_subcommand(1);
  app.fallthrough();  // --json and --socket also after the command

  auto* status = app.add_subcommand("status", "the daemon's state, sensor and memory");
  auto* users = app.add_subcommand("users", "the users you may see");
  std::string name, sex, user, kind, unit, from_time;
  int birth_year = 0;
  double height_m = 0, value = 0, timeout_s = 300;
  long long owner_uid = -1, scan_id = 0;
  bool wait = false, csv = false, attempts = false;
  auto* add_user = app.add_subcommand("add-user", "enrol a user; prints the new id");
  add_user->add_option("name", name, "display name")->required();
  add_user->add_option("--sex", sex, "f | m")->check(CLI::IsMember({"f", "m"}));
  add_user->add_option("--birth-year", birth_year)->check(CLI::Range(1900, 2100));
  add_user->add_option("--height-m", height_m)->check(CLI::Range(0.5, 2.5));
  add_user->add_option("--owner-uid", owner_uid, "enrol for another uid (admins)");
  auto* scan = app.add_subcommand("scan", "start a scan of USER");
  scan->add_option("user", user, "user id or name")->required();
  scan->add_flag("--wait", wait, "wait for the result and print it");
  scan->add_option("--timeout", timeout_s, "seconds to wait with --wait")->capture_default_str();
  auto* history = app.add_subcommand("history", "a user's stored measurements and reference values");
  history->add_option("user", user, "user id or name")->required();
  history->add_flag("--csv", csv, "one CSV row per scan");
  history->add_flag("--attempts", attempts, "every attempt, not only stored scans");
  auto* add_ref = app.add_subcommand("add-reference", "enter a reference value (weight kg|lb, waist/neck/hip/height cm|m|in)");
  add_ref->add_option("user", user)->required();
  add_ref->add_option("kind", kind, "weight | waist | neck | hip | height")->required();
  add_ref->add_option("value", value)->required();
  add_ref->add_option("unit", unit, "kg | lb | cm | m | in")->required();
  auto* del = app.add_subcommand("delete-user", "delete a user with all their scans (admins)");
  del->add_option("user", user)->required();
  auto* get_scan = app.add_subcommand("get-scan", "one stored scan");
  get_scan->add_option("id", scan_id)->required();
  auto* backup = app.add_subcommand("backup", "write an online backup of the database (admins)");
  auto* watch = app.add_subcommand("watch", "print the daemon's events until interrupted");
  auto* cancel = app.add_subcommand("cancel", "cancel the scan in progress");

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::Success& e) {  // --version
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "facemorphctl: %s (see --help)\n", e.what());
    return kBadInput;
  }
  try {
    Connection conn(socket_path);
    if (status->parsed()) {
      const auto m = ok_or_die(conn.call(Op::kStatus, json::object()));
      if (as_json) {
        print_json(m.body);
      } else {
        const json& b = m.body;
        std::printf("state     %s\nversion   %s\nsensor    %s (%s)\nscans     %lld since start, %lld frames dropped\nmemory    VmRSS %lld KiB, VmHWM %lld KiB\n",
                    b.value("state", std::string()).c_str(), b.value("version", std::string()).c_str(),
                    b["sensor"].value("spec", std::string()).c_str(), b["sensor"].value("model", std::string()).c_str(),
                    b.value("scans_finished", 0LL), b.value("frames_dropped_total", 0LL), b["memory"].value("vm_rss_kib", 0LL),
                    b["memory"].value("vm_hwm_kib", 0LL));
        if (const json* a = b["sensor"].contains("auto") ? &b["sensor"]["auto"] : nullptr; a != nullptr && a->is_object()) {
          // sensor=auto: what it took, and how many devices its last enumeration saw.
          const json& ch = (*a)["chosen"];
          std::printf("auto      %s; %lld device(s) seen\n",
                      ch.is_object() ? (ch.value("library", std::string()) + " " + ch.value("model", std::string()) +
                                        (ch.value("id", std::string()).empty() ? "" : " " + ch.value("id", std::string())))
                                           .c_str()
                                     : "nothing taken yet",
                      a->value("devices_seen", 0LL));
        }
        if (b.contains("storage") && b["storage"].is_object()) {
          const json& st = b["storage"];
          std::printf("storage   %lld MiB free%s\n", st.value("free_bytes", 0LL) >> 20,
                      st.value("low", false) ? " (LOW: below state_min_free_mb, no new scans)" : "");
        }
      }
    } else if (users->parsed()) {
      const auto m = ok_or_die(conn.call(Op::kUserList, json::object()));
      if (as_json) {
        print_json(m.body["users"]);
      } else {
        std::printf("%6s  %-24s %10s  %s\n", "id", "name", "owner uid", "enrolled");
        for (const json& u : m.body["users"]) {
          std::printf("%6lld  %-24s %10lld  %s\n", u.value("id", 0LL), u.value("name", std::string()).c_str(), u.value("owner_uid", 0LL),
                      u.value("created", std::string()).c_str());
        }
      }
    } else if (add_user->parsed()) {
      json p{{"name", name}};
      if (!sex.empty()) p["sex"] = sex;
      if (birth_year > 0) p["birth_year"] = birth_year;
      if (height_m > 0) p["height_m"] = height_m;
      if (owner_uid >= 0) p["owner_uid"] = owner_uid;
      const auto m = ok_or_die(conn.call(Op::kUserAdd, p));
      if (as_json) {
        print_json(json{{"id", m.body["user_id"]}});
      } else {
        std::printf("%lld\n", m.body.value("user_id", 0LL));
      }
    } else if (scan->parsed()) {
      if (wait) (void)ok_or_die(conn.call(Op::kSubscribe, json::object()));
      const auto m = ok_or_die(conn.call(Op::kScanStart, json{{"user", user_ref(user)}}));
      const long long attempt = m.body.value("attempt", 0LL);
      if (!wait) {
        if (as_json) {
          print_json(m.body);
        } else {
          std::printf("scan %lld started for user %lld\n", attempt, m.body.value("user_id", 0LL));
        }
        return kOk;
      }
      if (!as_json) std::fprintf(stderr, "facemorphctl: scan %lld started; turn the head slowly left and right...\n", attempt);
      return wait_for_scan(conn, attempt, timeout_s, as_json);
    } else if (history->parsed()) {
      json p{{"user", user_ref(user)}};
      if (attempts) p["attempts"] = true;
      const auto m = ok_or_die(conn.call(Op::kHistory, p));
      if (as_json) {
        print_json(m.body["scans"]);
      } else {
        print_history(m.body, csv);
      }
    } else if (add_ref->parsed()) {
      const auto m = ok_or_die(conn.call(Op::kReferenceAdd, json{{"user", user_ref(user)}, {"kind", kind}, {"value", value}, {"unit", unit}}));
      if (as_json) {
        print_json(json{{"id", m.body["reference_id"]}});
      } else {
        std::printf("%lld\n", m.body.value("reference_id", 0LL));
      }
    } else if (del->parsed()) {
      const auto m = ok_or_die(conn.call(Op::kUserDelete, json{{"user", user_ref(user)}}));
      if (as_json) {
        print_json(m.body);
      } else {
        std::printf("user %lld deleted\n", m.body.value("user_id", 0LL));
      }
    } else if (get_scan->parsed()) {
      const auto m = ok_or_die(conn.call(Op::kScanGet, json{{"scan", scan_id}}));
      if (as_json) {
        print_json(m.body["scan"]);
      } else {
        print_scan_table(m.body["scan"]);
      }
    } else if (backup->parsed()) {
      const auto m = ok_or_die(conn.call(Op::kBackup, json::object(), 600.0));
      if (as_json) {
        print_json(m.body);
      } else {
        std::printf("%s (%lld bytes)\n", m.body.value("path", std::string()).c_str(), m.body.value("bytes", 0LL));
      }
    } else if (cancel->parsed()) {
      const auto m = ok_or_die(conn.call(Op::kScanCancel, json::object()));
      if (as_json) {
        print_json(m.body);
      } else {
        std::printf(m.body.value("cancelled", false) ? "cancelled\n" : "no scan in progress\n");
      }
    } else if (watch->parsed()) {
      (void)ok_or_die(conn.call(Op::kSubscribe, json::object()));
      for (;;) {
        const fm::proto::Message m = conn.read_message(1e9);
        if (!m.is_event) continue;
        std::printf("%s\n", m.body.dump(-1, ' ', false, json::error_handler_t::replace).c_str());
        std::fflush(stdout);
      }
    }
  } catch (const Exit& e) {
    return e.status;
  }
  return kOk;
}
