#include "daemon/log.h"

#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <mutex>

namespace fm::daemon {
namespace {

// The log's state: the one piece of process-wide state the daemon has (stderr is process-wide too).
struct LogState {
  std::mutex mu;
  LogConfig cfg;
  double tokens = 50.0;
  double last_s = -1.0;
  std::uint64_t suppressed = 0, suppressed_total = 0;
};

LogState& state() {
  static LogState s;  // function-local: constructed on first use, no static-init order issue
  return s;
}

double now_s() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

void write_line(int prio, const char* text) {
  char line[1100];
  const int n = std::snprintf(line, sizeof line, "<%d>%s\n", prio, text);
  if (n > 0) (void)!::write(STDERR_FILENO, line, std::min<std::size_t>(static_cast<std::size_t>(n), sizeof line - 1));
}

}  // namespace

void configure_log(const LogConfig& cfg) {
  LogState& s = state();
  std::lock_guard lock(s.mu);
  s.cfg = cfg;
  s.tokens = cfg.burst;
}

void log(LogLevel level, const char* fmt, ...) {
  LogState& s = state();
  std::lock_guard lock(s.mu);
  if (static_cast<int>(level) > static_cast<int>(s.cfg.level)) return;
  const double t = now_s();
  if (s.last_s >= 0) s.tokens = std::min<double>(s.cfg.burst, s.tokens + (t - s.last_s) * s.cfg.per_second);
  s.last_s = t;
  if (s.tokens < 1.0) {
    ++s.suppressed;
    ++s.suppressed_total;
    return;
  }
  s.tokens -= 1.0;
  if (s.suppressed > 0) {
    char note[96];
    std::snprintf(note, sizeof note, "(%llu log messages suppressed by the rate limit)", static_cast<unsigned long long>(s.suppressed));
    write_line(static_cast<int>(LogLevel::kNotice), note);
    s.suppressed = 0;
  }
  char text[1024];
  va_list ap;
  va_start(ap, fmt);
  std::vsnprintf(text, sizeof text, fmt, ap);
  va_end(ap);
  for (char* c = text; *c != '\0'; ++c) {
    if (*c == '\n' || *c == '\r') *c = ' ';
  }
  write_line(static_cast<int>(level), text);
}

std::uint64_t log_suppressed_total() {
  LogState& s = state();
  std::lock_guard lock(s.mu);
  return s.suppressed_total;
}

}  // namespace fm::daemon
