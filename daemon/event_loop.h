// The daemon's one event loop (STYLE G14; chrony's SCH_MainLoop): epoll over file descriptors,
// each with its handler; timers are timerfds, signals a signalfd, the worker an eventfd, all
// plain descriptors here. Single-threaded: handlers run on the loop's thread, one at a time.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>

#include "algo/core/result.h"

namespace fm::daemon {

class EventLoop {
 public:
  using Handler = std::function<void(std::uint32_t events)>;  // EPOLLIN | EPOLLOUT | EPOLLHUP | ...

  static Result<EventLoop> create();
  EventLoop(EventLoop&& o) noexcept;
  EventLoop& operator=(EventLoop&&) = delete;
  EventLoop(const EventLoop&) = delete;
  ~EventLoop();

  // Watches fd for `events` (EPOLLIN, EPOLLOUT, ...). The loop does not own fd. A handler may
  // add, modify or remove descriptors, its own included.
  Status add(int fd, std::uint32_t events, Handler h);
  Status modify(int fd, std::uint32_t events);
  void remove(int fd) noexcept;

  // Runs until stop(); returns after the handler that called stop() returns.
  Status run();
  void stop() noexcept { running_ = false; }

 private:
  explicit EventLoop(int epfd) : epfd_(epfd) {}
  struct Entry {
    std::uint32_t generation;  // events carry it: a stale event of a removed (or reused) fd is skipped
    std::shared_ptr<Handler> handler;  // kept alive while it runs, even if it removes itself
  };
  int epfd_ = -1;
  bool running_ = false;
  std::uint32_t next_generation_ = 1;
  std::map<int, Entry> handlers_;
};

// A timerfd (CLOCK_MONOTONIC), owned: periodic if interval_ms > 0, else one-shot.
class TimerFd {
 public:
  static Result<TimerFd> create();
  TimerFd(TimerFd&& o) noexcept : fd_(o.fd_) { o.fd_ = -1; }
  TimerFd& operator=(TimerFd&& o) noexcept;
  ~TimerFd();
  Status arm(std::int64_t first_ms, std::int64_t interval_ms);
  Status disarm() { return arm(0, 0); }
  std::uint64_t consume() noexcept;  // expirations since the last read (0 if none)
  int fd() const noexcept { return fd_; }

 private:
  explicit TimerFd(int fd) : fd_(fd) {}
  int fd_ = -1;
};

// An eventfd, owned: another thread calls signal(); the loop sees EPOLLIN and calls consume().
class EventFd {
 public:
  static Result<EventFd> create();
  EventFd(EventFd&& o) noexcept : fd_(o.fd_) { o.fd_ = -1; }
  EventFd& operator=(EventFd&&) = delete;
  ~EventFd();
  void signal() noexcept;
  std::uint64_t consume() noexcept;
  int fd() const noexcept { return fd_; }

 private:
  explicit EventFd(int fd) : fd_(fd) {}
  int fd_ = -1;
};

// Blocks SIGTERM, SIGINT, SIGHUP and SIGPIPE (ignored) for the process and delivers the first
// three through a signalfd. Create it before any thread starts, so that every thread inherits
// the mask.
class SignalFd {
 public:
  static Result<SignalFd> create();
  SignalFd(SignalFd&& o) noexcept : fd_(o.fd_) { o.fd_ = -1; }
  SignalFd& operator=(SignalFd&&) = delete;
  ~SignalFd();
  int read_signal() noexcept;  // the signal number, 0 if none
  int fd() const noexcept { return fd_; }

 private:
  explicit SignalFd(int fd) : fd_(fd) {}
  int fd_ = -1;
};

}  // namespace fm::daemon
