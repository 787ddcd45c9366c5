// systemd integration without libsystemd (as chrony does it): the notify datagram
// (sd_notify(3): READY=1, STATUS=..., WATCHDOG=1, STOPPING=1) to $NOTIFY_SOCKET, the watchdog
// interval from $WATCHDOG_USEC / $WATCHDOG_PID, and socket activation ($LISTEN_FDS /
// $LISTEN_PID, sd_listen_fds(3)). Without the variables (run by hand) every call is a no-op.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace fm::daemon {

class Notifier {
 public:
  // Reads $NOTIFY_SOCKET (a path, or "@name" for the abstract namespace) once.
  static Notifier from_environment();
  Notifier() = default;
  Notifier(Notifier&& o) noexcept : fd_(o.fd_), addr_(std::move(o.addr_)) { o.fd_ = -1; }
  Notifier& operator=(Notifier&& o) noexcept;
  Notifier(const Notifier&) = delete;
  ~Notifier();

  bool enabled() const noexcept { return fd_ >= 0; }
  // Sends `state` ("READY=1\nSTATUS=idle") without blocking; false when disabled or the send
  // failed (a receiver whose queue is full loses the message rather than stalling us).
  bool notify(std::string_view state) const noexcept;

 private:
  int fd_ = -1;
  std::string addr_;
};

// The watchdog interval systemd expects pings within (WATCHDOG_USEC, if WATCHDOG_PID is unset or
// ours), in microseconds; 0 when there is no watchdog.
std::uint64_t watchdog_usec_from_environment();

// Descriptors passed by socket activation (fd 3 onwards) when LISTEN_PID is ours; empty
// otherwise. Unsets the variables (so children do not see them) and sets FD_CLOEXEC.
std::vector<int> listen_fds_from_environment();

}  // namespace fm::daemon
