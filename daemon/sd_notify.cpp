#include "daemon/sd_notify.h"

#include <fcntl.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstddef>
#include <cstdlib>
#include <cstring>

namespace fm::daemon {
namespace {

bool parse_u64(const char* s, std::uint64_t& out) {
  if (s == nullptr || *s == '\0') return false;
  char* end = nullptr;
  errno = 0;
  const unsigned long long v = std::strtoull(s, &end, 10);
  if (errno != 0 || *end != '\0') return false;
  out = v;
  return true;
}

bool pid_is_ours(const char* var) {
  const char* p = std::getenv(var);
  if (p == nullptr) return true;  // unset: meant for us
  std::uint64_t pid = 0;
  return parse_u64(p, pid) && pid == static_cast<std::uint64_t>(::getpid());
}

}  // namespace

Notifier Notifier::from_environment() {
  Notifier n;
  const char* path = std::getenv("NOTIFY_SOCKET");
  if (path == nullptr || (path[0] != '/' && path[0] != '@') || std::strlen(path) >= sizeof(sockaddr_un{}.sun_path)) return n;
  n.fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  n.addr_ = path;
  return n;
}

Notifier& Notifier::operator=(Notifier&& o) noexcept {
  if (this != &o) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = o.fd_;
    addr_ = std::move(o.addr_);
    o.fd_ = -1;
  }
  return *this;
}

Notifier::~Notifier() {
  if (fd_ >= 0) ::close(fd_);
}

bool Notifier::notify(std::string_view state) const noexcept {
  if (fd_ < 0) return false;
  sockaddr_un sa{};
  sa.sun_family = AF_UNIX;
  std::memcpy(sa.sun_path, addr_.data(), addr_.size());
  if (sa.sun_path[0] == '@') sa.sun_path[0] = '\0';  // abstract namespace
  const auto len = static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + addr_.size());
  // MSG_DONTWAIT: a receiver that does not read (its queue full) must never stall the event loop;
  // the message is dropped instead.
  return ::sendto(fd_, state.data(), state.size(), MSG_NOSIGNAL | MSG_DONTWAIT, reinterpret_cast<const sockaddr*>(&sa), len) ==
         static_cast<ssize_t>(state.size());
}

std::uint64_t watchdog_usec_from_environment() {
  std::uint64_t usec = 0;
  if (!parse_u64(std::getenv("WATCHDOG_USEC"), usec) || !pid_is_ours("WATCHDOG_PID")) return 0;
  return usec;
}

std::vector<int> listen_fds_from_environment() {
  std::vector<int> fds;
  std::uint64_t n = 0;
  const bool ours = std::getenv("LISTEN_PID") != nullptr && pid_is_ours("LISTEN_PID");
  if (ours && parse_u64(std::getenv("LISTEN_FDS"), n) && n < 64) {
    for (int fd = 3; fd < 3 + static_cast<int>(n); ++fd) {
      (void)::fcntl(fd, F_SETFD, FD_CLOEXEC);
      fds.push_back(fd);
    }
  }
  ::unsetenv("LISTEN_PID");
  ::unsetenv("LISTEN_FDS");
  ::unsetenv("LISTEN_FDNAMES");
  return fds;
}

}  // namespace fm::daemon
