// The daemon's log: one line per message on stderr with the sd-daemon priority prefix ("<3>",
// sd-daemon(3)), which journald turns into the priority; rate-limited so that a fault repeating
// every frame cannot fill the journal or the SD card (a bounded log, as the board needs).
// Thread-safe (the worker logs too).
#pragma once

#include <cstdarg>
#include <cstdint>

namespace fm::daemon {

enum class LogLevel : std::uint8_t { kError = 3, kWarning = 4, kNotice = 5, kInfo = 6, kDebug = 7 };

struct LogConfig {
  LogLevel level = LogLevel::kInfo;  // messages above (less severe than) this are dropped
  int burst = 50;                    // messages allowed at once ...
  double per_second = 5.0;           // ... then this many a second; the rest are counted and reported
};

void configure_log(const LogConfig& cfg);

// printf-style; one line (newlines in the text become spaces).
void log(LogLevel level, const char* fmt, ...) __attribute__((format(printf, 2, 3)));

// Messages dropped by the rate limit since start (for status).
std::uint64_t log_suppressed_total();

}  // namespace fm::daemon
