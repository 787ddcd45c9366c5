#include "daemon/event_loop.h"

#include <sys/epoll.h>
#include <sys/eventfd.h>
#include <sys/signalfd.h>
#include <sys/timerfd.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <csignal>
#include <cstring>

namespace fm::daemon {
namespace {

Error sys_error(const char* what) { return make_error(ErrorCode::kIo, std::string(what) + ": " + std::strerror(errno)); }

void close_fd(int& fd) noexcept {
  if (fd >= 0) ::close(fd);
  fd = -1;
}

}  // namespace

Result<EventLoop> EventLoop::create() {
  const int fd = ::epoll_create1(EPOLL_CLOEXEC);
  if (fd < 0) return sys_error("epoll_create1");
  return EventLoop(fd);
}

EventLoop::EventLoop(EventLoop&& o) noexcept
    : epfd_(o.epfd_), running_(o.running_), next_generation_(o.next_generation_), handlers_(std::move(o.handlers_)) {
  o.epfd_ = -1;
}

EventLoop::~EventLoop() { close_fd(epfd_); }

Status EventLoop::add(int fd, std::uint32_t events, Handler h) {
  const std::uint32_t gen = next_generation_++;
  epoll_event ev{};
  ev.events = events;
  ev.data.u64 = (static_cast<std::uint64_t>(gen) << 32) | static_cast<std::uint32_t>(fd);
  if (::epoll_ctl(epfd_, EPOLL_CTL_ADD, fd, &ev) != 0) return sys_error("epoll_ctl(ADD)");
  handlers_[fd] = Entry{gen, std::make_shared<Handler>(std::move(h))};
  return {};
}

Status EventLoop::modify(int fd, std::uint32_t events) {
  const auto it = handlers_.find(fd);
  if (it == handlers_.end()) return make_error(ErrorCode::kInvalidArgument, "epoll: modify of an unwatched fd");
  epoll_event ev{};
  ev.events = events;
  ev.data.u64 = (static_cast<std::uint64_t>(it->second.generation) << 32) | static_cast<std::uint32_t>(fd);
  if (::epoll_ctl(epfd_, EPOLL_CTL_MOD, fd, &ev) != 0) return sys_error("epoll_ctl(MOD)");
  return {};
}

void EventLoop::remove(int fd) noexcept {
  const auto it = handlers_.find(fd);
  if (it == handlers_.end()) return;
  (void)::epoll_ctl(epfd_, EPOLL_CTL_DEL, fd, nullptr);
  handlers_.erase(it);
}

Status EventLoop::run() {
  running_ = true;
  std::array<epoll_event, 32> events{};
  while (running_) {
    const int n = ::epoll_wait(epfd_, events.data(), static_cast<int>(events.size()), -1);
    if (n < 0) {
      if (errno == EINTR) continue;
      return sys_error("epoll_wait");
    }
    for (int i = 0; i < n && running_; ++i) {
      const auto fd = static_cast<int>(events[static_cast<std::size_t>(i)].data.u64 & 0xffffffffu);
      const auto gen = static_cast<std::uint32_t>(events[static_cast<std::size_t>(i)].data.u64 >> 32);
      const auto it = handlers_.find(fd);
      if (it == handlers_.end() || it->second.generation != gen) continue;  // removed during this batch
      const std::shared_ptr<Handler> h = it->second.handler;
      (*h)(events[static_cast<std::size_t>(i)].events);
    }
  }
  return {};
}

Result<TimerFd> TimerFd::create() {
  const int fd = ::timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC);
  if (fd < 0) return sys_error("timerfd_create");
  return TimerFd(fd);
}

TimerFd& TimerFd::operator=(TimerFd&& o) noexcept {
  if (this != &o) {
    close_fd(fd_);
    fd_ = o.fd_;
    o.fd_ = -1;
  }
  return *this;
}

TimerFd::~TimerFd() { close_fd(fd_); }

Status TimerFd::arm(std::int64_t first_ms, std::int64_t interval_ms) {
  itimerspec spec{};
  const auto ts = [](std::int64_t ms) {
    timespec t{};
    t.tv_sec = static_cast<time_t>(ms / 1000);
    t.tv_nsec = static_cast<long>((ms % 1000) * 1000000);
    return t;
  };
  const std::int64_t interval = interval_ms > 0 ? interval_ms : 0;
  spec.it_value = ts(first_ms > 0 ? first_ms : interval);  // 0 (both unset) disarms
  spec.it_interval = ts(interval);
  if (::timerfd_settime(fd_, 0, &spec, nullptr) != 0) return sys_error("timerfd_settime");
  return {};
}

std::uint64_t TimerFd::consume() noexcept {
  std::uint64_t n = 0;
  if (::read(fd_, &n, sizeof n) != static_cast<ssize_t>(sizeof n)) return 0;
  return n;
}

Result<EventFd> EventFd::create() {
  const int fd = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (fd < 0) return sys_error("eventfd");
  return EventFd(fd);
}

EventFd::~EventFd() { close_fd(fd_); }

void EventFd::signal() noexcept {
  const std::uint64_t one = 1;
  (void)!::write(fd_, &one, sizeof one);  // EAGAIN only when the counter is saturated: still readable
}

std::uint64_t EventFd::consume() noexcept {
  std::uint64_t n = 0;
  if (::read(fd_, &n, sizeof n) != static_cast<ssize_t>(sizeof n)) return 0;
  return n;
}

Result<SignalFd> SignalFd::create() {
  std::signal(SIGPIPE, SIG_IGN);  // a client that hangs up must not kill us: send() reports EPIPE
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGHUP);
  if (::pthread_sigmask(SIG_BLOCK, &set, nullptr) != 0) return sys_error("pthread_sigmask");
  const int fd = ::signalfd(-1, &set, SFD_NONBLOCK | SFD_CLOEXEC);
  if (fd < 0) return sys_error("signalfd");
  return SignalFd(fd);
}

SignalFd::~SignalFd() { close_fd(fd_); }

int SignalFd::read_signal() noexcept {
  signalfd_siginfo si{};
  if (::read(fd_, &si, sizeof si) != static_cast<ssize_t>(sizeof si)) return 0;
  return static_cast<int>(si.ssi_signo);
}

}  // namespace fm::daemon
