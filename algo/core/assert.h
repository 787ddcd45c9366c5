// FM_ASSERT: a broken precondition is a bug. It stays on in release builds,
// prints one line and aborts (systemd restarts the daemon; STYLE G10.1).
#pragma once

namespace fm::detail {
[[noreturn]] void assert_fail(const char* cond, const char* msg, const char* file, int line) noexcept;
}  // namespace fm::detail

#define FM_ASSERT(cond, msg)                                          \
  do {                                                                \
    if (!(cond)) ::fm::detail::assert_fail(#cond, msg, __FILE__, __LINE__); \
  } while (false)
