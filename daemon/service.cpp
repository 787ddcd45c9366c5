#include "daemon/service.h"

#include <sys/epoll.h>
#include <sys/socket.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <limits>

#include "daemon/log.h"

namespace fm::daemon {
namespace {

// The LEDs' clock: CLOCK_MONOTONIC (steady_clock) in ms, the timerfd's clock.
std::int64_t led_clock_ms() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

using json = nlohmann::json;
using ojson = nlohmann::ordered_json;
using proto::Code;
using Clock = std::chrono::steady_clock;

// A string status reports, null when not given.
ojson or_null(const std::string& s) { return s.empty() ? ojson(nullptr) : ojson(s); }

std::int64_t unix_ms_now() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
}

std::string iso_time(std::int64_t unix_ms) {
  const std::time_t t = static_cast<std::time_t>(unix_ms / 1000);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

Code code_for(const Error& e) {
  switch (e.code) {
    case ErrorCode::kNotFound: return Code::kNotFound;
    case ErrorCode::kInvalidArgument: return Code::kBadRequest;
    default: return Code::kStorage;
  }
}

ojson user_json(const storage::User& u) {
  ojson j;
  j["id"] = u.id.value;
  j["name"] = u.display_name;
  j["owner_uid"] = u.owner_uid;
  j["created_ms"] = u.created_ms;
  j["created"] = iso_time(u.created_ms);
  j["sex"] = u.sex ? json(*u.sex) : json(nullptr);
  j["birth_year"] = u.birth_year ? json(*u.birth_year) : json(nullptr);
  j["height_m"] = u.height_m ? json(*u.height_m) : json(nullptr);
  return j;
}

ojson reference_json(const storage::Reference& r) {
  return {{"time_ms", r.time_ms}, {"time", iso_time(r.time_ms)}, {"kind", r.kind},
          {"value", r.value},     {"unit", r.unit},               {"value_si", r.value_si}};
}

}  // namespace

MemoryUse memory_use() {
  MemoryUse m;
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line)) {
    long long v = 0;
    if (std::sscanf(line.c_str(), "VmRSS: %lld kB", &v) == 1) m.rss_kib = v;
    if (std::sscanf(line.c_str(), "VmHWM: %lld kB", &v) == 1) m.hwm_kib = v;
  }
  return m;
}

Service::Service(const DaemonConfig& cfg, const ServiceIdentity& id, const ServiceInfo& info, EventLoop& loop,
                 storage::MeasurementStore store, SensorManager sensor, OpenedLeds leds, Worker& worker, FrameRing& ring,
                 EventFd& worker_wake, const Notifier& notifier, int listen_fd)
    : cfg_(cfg),
      id_(id),
      info_(info),
      loop_(loop),
      store_(std::move(store)),
      sensor_(std::move(sensor)),
      worker_(worker),
      ring_(ring),
      worker_wake_(worker_wake),
      notifier_(notifier),
      listen_fd_(listen_fd),
      leds_(std::move(leds)),
      led_controller_(*leds_.leds),
      started_(Clock::now()) {
  free_slots_.reserve(static_cast<std::size_t>(ring_.slots()));
  for (int i = ring_.slots() - 1; i >= 0; --i) free_slots_.push_back(i);
  after_last_frame_ms_.reserve(kMaxProfileScans);
  rss_after_scan_kib_.reserve(kMaxProfileScans);
}

Service::~Service() {
  for (auto& [fd, c] : clients_) ::close(fd);
  if (listen_fd_ >= 0) ::close(listen_fd_);
}

Status Service::attach(std::uint64_t watchdog_usec) {
  for (auto* t : {&housekeeping_, &watchdog_, &frame_timer_, &head_timer_, &sensor_retry_, &sensor_timeout_, &led_timer_}) {
    auto made = TimerFd::create();
    if (!made) return std::move(made).error();
    t->emplace(std::move(*made));
  }
  if (auto s = loop_.add(listen_fd_, EPOLLIN, [this](std::uint32_t) { on_accept(); }); !s) return s;
  if (auto s = loop_.add(worker_wake_.fd(), EPOLLIN, [this](std::uint32_t) { on_worker(); }); !s) return s;
  if (auto s = loop_.add(housekeeping_->fd(), EPOLLIN, [this](std::uint32_t) { on_housekeeping(); }); !s) return s;
  if (auto s = housekeeping_->arm(1000, 1000); !s) return s;
  if (auto s = loop_.add(frame_timer_->fd(), EPOLLIN, [this](std::uint32_t) { on_frame_timer(); }); !s) return s;
  if (auto s = loop_.add(head_timer_->fd(), EPOLLIN, [this](std::uint32_t) {
        if (head_timer_->consume() == 0 || !scan_ || state_ != State::kWaitingForHead) return;
        log(LogLevel::kNotice, "scan %lld: no head in view for %.0f s", static_cast<long long>(scan_->job.attempt), cfg_.head_wait_s);
        end_scan_source();
        worker_.stop_scan(StopReason::kTimeout);
        set_state(State::kProcessing);
      });
      !s) {
    return s;
  }
  if (sensor_.is_live()) {
    if (auto s = loop_.add(sensor_retry_->fd(), EPOLLIN, [this](std::uint32_t) { on_sensor_retry(); }); !s) return s;
    if (auto s = sensor_retry_->arm(3000, 3000); !s) return s;  // a bounded retry while the sensor is absent
    if (auto s = loop_.add(sensor_timeout_->fd(), EPOLLIN, [this](std::uint32_t) {
          if (sensor_timeout_->consume() == 0) return;
          char why[96];
          std::snprintf(why, sizeof why, "sensor lost: no frame for %.1f s", cfg_.sensor_timeout_s);
          sensor_lost(why);
        });
        !s) {
      return s;
    }
    watch_sensor();
    if (!sensor_.available()) log(LogLevel::kWarning, "no sensor yet (%s): retrying every 3 s", sensor_.last_error().c_str());
    if (cfg_.hotplug == "on") {
      // A sensor plugged in is opened at once (below); the 3 s retry stays, for a libusb
      // without hot-plug and for a device that enumerates but is not ready at its arrival.
      auto h = UsbHotplug::open();
      if (h) {
        hotplug_ = std::move(*h);
        for (int fd : hotplug_->poll_fds()) {
          if (auto s = loop_.add(fd, EPOLLIN, [this](std::uint32_t) { on_usb_hotplug(); }); !s) return s;
        }
        hotplug_state_ = "libusb";
        log(LogLevel::kInfo, "USB hot-plug: watching the sensors' USB ids");
      } else {
        hotplug_state_ = "unavailable: " + h.error().message;
        log(LogLevel::kWarning, "%s; a sensor plugged in is found by the 3 s retry", h.error().message.c_str());
      }
    }
  }
  if (auto s = loop_.add(led_timer_->fd(), EPOLLIN, [this](std::uint32_t) { on_led_timer(); }); !s) return s;
  if (leds_.degraded) {
    log(LogLevel::kWarning, "%s (leds = %s); degraded, running without LEDs", leds_.degraded->message.c_str(),
        led_backend_name(cfg_.leds.backend));
  } else {
    log(LogLevel::kInfo, "leds: %s", leds_.leds->describe().c_str());
  }
  show_leds(base_led_state());
  if (watchdog_usec > 0) {
    if (auto s = loop_.add(watchdog_->fd(), EPOLLIN, [this](std::uint32_t) { on_watchdog(); }); !s) return s;
    const auto half_ms = static_cast<std::int64_t>(std::max<std::uint64_t>(watchdog_usec / 2000, 1));
    if (auto s = watchdog_->arm(half_ms, half_ms); !s) return s;
  }
  return {};
}

const char* Service::state_name(State s) noexcept {
  switch (s) {
    case State::kIdle: return "idle";
    case State::kWaitingForHead: return "waiting_for_head";
    case State::kCapturing: return "capturing";
    case State::kProcessing: return "processing";
  }
  return "?";
}

void Service::set_state(State s) {
  if (s == state_) return;
  state_ = s;
  if (s == State::kWaitingForHead) capture_hint_.reset();
  show_leds(base_led_state());
  std::string status = "STATUS=";
  if (s == State::kIdle) {
    status += "idle, " + std::to_string(scans_finished_) + " scans since start";
  } else {
    status += std::string(state_name(s)) + " (scan " + std::to_string(scan_ ? scan_->job.attempt : 0) + ")";
  }
  notifier_.notify(status);
  ojson body{{"state", state_name(s)}};
  if (scan_) body["attempt"] = scan_->job.attempt;
  broadcast_event("state", body, std::nullopt);
  if (scan_) {
    ojson mine = body;
    mine["user_id"] = scan_->job.user.value;
    broadcast_event("state_detail", mine, scan_->owner_uid);
  }
}

Role Service::role_of(uid_t uid, gid_t gid, const std::vector<gid_t>& groups) const {
  const auto member = [&](gid_t g) {
    return g != static_cast<gid_t>(-1) && (gid == g || std::find(groups.begin(), groups.end(), g) != groups.end());
  };
  if (uid == 0 || uid == id_.daemon_uid || member(id_.admin_gid)) return Role::kAdmin;
  if (member(id_.user_gid)) return Role::kUser;
  return Role::kNone;
}

void Service::on_accept() {
  for (;;) {
    const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (fd < 0) {
      if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) log(LogLevel::kWarning, "accept: %s", std::strerror(errno));
      return;
    }
    if (stopping_ || static_cast<int>(clients_.size()) >= cfg_.max_clients) {
      const std::string line = proto::error_reply(nullptr, Code::kBusy, stopping_ ? "the daemon is stopping" : "too many clients");
      (void)!::send(fd, line.data(), line.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
      ::close(fd);
      ++clients_refused_;
      continue;
    }
    Client c;
    c.fd = fd;
    ucred cred{};
    socklen_t len = sizeof cred;
    if (::getsockopt(fd, SOL_SOCKET, SO_PEERCRED, &cred, &len) != 0) {
      ::close(fd);
      continue;
    }
    c.uid = cred.uid;
    c.gid = cred.gid;
    std::vector<gid_t> groups(64);
    socklen_t glen = static_cast<socklen_t>(groups.size() * sizeof(gid_t));
    if (::getsockopt(fd, SOL_SOCKET, SO_PEERGROUPS, groups.data(), &glen) == 0) {
      groups.resize(glen / sizeof(gid_t));
    } else if (errno == ERANGE) {
      groups.resize(glen / sizeof(gid_t));
      if (::getsockopt(fd, SOL_SOCKET, SO_PEERGROUPS, groups.data(), &glen) != 0) groups.clear();
    } else {
      groups.clear();
    }
    c.groups = std::move(groups);
    c.role = role_of(c.uid, c.gid, c.groups);
    c.last_activity = Clock::now();
    if (auto s = loop_.add(fd, EPOLLIN | EPOLLRDHUP, [this, fd](std::uint32_t ev) { on_client(fd, ev); }); !s) {
      ::close(fd);
      continue;
    }
    clients_.emplace(fd, std::move(c));
  }
}

void Service::on_client(int fd, std::uint32_t events) {
  auto it = clients_.find(fd);
  if (it == clients_.end()) return;
  Client& c = it->second;
  if (events & EPOLLOUT) {
    flush(c);
    if (!clients_.count(fd)) return;
  }
  if (events & (EPOLLIN | EPOLLHUP | EPOLLERR | EPOLLRDHUP)) {
    // One read per wake-up: the loop is level-triggered, so what is left comes back at the next
    // epoll_wait, after the other clients' turns. Reading on until EAGAIN let one fast client
    // (it sends its next request as soon as it has the reply) or a 10 MB line hold the loop.
    char buf[16384];
    for (;;) {
      const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
      if (n > 0) {
        c.last_activity = Clock::now();
        if (c.in.empty()) c.line_started = c.last_activity;
        c.in.append(buf, static_cast<std::size_t>(n));
        std::size_t start = 0;
        for (;;) {
          const std::size_t nl = c.in.find('\n', start);
          if (nl == std::string::npos) break;
          handle_line(c, std::string_view(c.in).substr(start, nl - start));
          if (!clients_.count(fd)) return;
          start = nl + 1;
        }
        c.in.erase(0, start);
        if (start > 0 && !c.in.empty()) c.line_started = c.last_activity;  // the next request began in this read
        if (c.in.size() > proto::kMaxLineBytes) {
          send(c, proto::error_reply(nullptr, Code::kTooLarge,
                                     "request longer than " + std::to_string(proto::kMaxLineBytes) + " bytes; closing"));
          close_client(fd);
          return;
        }
        return;
      }
      if (n == 0) {  // the peer closed its end: replies already queued are dropped with it
        close_client(fd);
        return;
      }
      if (errno == EINTR) continue;
      if (errno == EAGAIN || errno == EWOULDBLOCK) break;
      close_client(fd);
      return;
    }
  }
}

void Service::handle_line(Client& c, std::string_view line) {
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  if (line.empty()) return;
  auto parsed = proto::parse_request(line);
  if (auto* err = std::get_if<proto::ProtocolError>(&parsed)) {
    send(c, proto::error_reply(err->id, err->code, err->message));
    return;
  }
  const proto::Request& r = std::get<proto::Request>(parsed);
  if (c.role == Role::kNone) {
    send(c, refuse(c, r,
                               "uid " + std::to_string(c.uid) + " is in neither group " + cfg_.user_group + " nor " + cfg_.admin_group));
    return;
  }
  send(c, handle(c, r));
}

// A forbidden request: logged with who asked and for which op, never with the request's
// parameters (names, values: the requester's data, or someone else's).
std::string Service::refuse(const Client& c, const proto::Request& r, const std::string& why) {
  log(LogLevel::kNotice, "refused: uid %u asked for %s (%s)", static_cast<unsigned>(c.uid), proto::op_name(r.op), why.c_str());
  return proto::error_reply(r.id, Code::kForbidden, why);
}

std::string Service::handle(Client& c, const proto::Request& r) {
  switch (r.op) {
    case proto::Op::kStatus: return op_status(c, r);
    case proto::Op::kUserAdd: return op_user_add(c, r);
    case proto::Op::kUserList: return op_user_list(c, r);
    case proto::Op::kUserGet: return op_user_get(c, r);
    case proto::Op::kUserDelete: return op_user_delete(c, r);
    case proto::Op::kScanStart: return op_scan_start(c, r);
    case proto::Op::kScanCancel: return op_scan_cancel(c, r);
    case proto::Op::kScanGet: return op_scan_get(c, r);
    case proto::Op::kHistory: return op_history(c, r);
    case proto::Op::kReferenceAdd: return op_reference_add(c, r);
    case proto::Op::kBackup: return op_backup(c, r);
    case proto::Op::kSubscribe:
      c.subscribed = true;
      return proto::ok_reply(r.id, ojson{{"subscribed", true}, {"state", state_name(state_)}});
  }
  return proto::error_reply(r.id, Code::kInternal, "unhandled op");
}

void Service::send(Client& c, std::string_view bytes) {
  if (c.out.size() + bytes.size() > cfg_.client_output_limit_bytes) {
    log(LogLevel::kWarning, "client uid %u does not read its replies (%zu bytes queued): disconnected", static_cast<unsigned>(c.uid),
        c.out.size());
    close_client(c.fd);
    return;
  }
  c.out.append(bytes);
  flush(c);
}

void Service::flush(Client& c) {
  while (!c.out.empty()) {
    const ssize_t n = ::send(c.fd, c.out.data(), c.out.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n > 0) {
      c.out.erase(0, static_cast<std::size_t>(n));
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
      (void)loop_.modify(c.fd, EPOLLIN | EPOLLRDHUP | EPOLLOUT);
      return;
    }
    close_client(c.fd);
    return;
  }
  (void)loop_.modify(c.fd, EPOLLIN | EPOLLRDHUP);
}

void Service::close_client(int fd) {
  loop_.remove(fd);
  ::close(fd);
  clients_.erase(fd);
}

void Service::broadcast_event(std::string_view event, const ojson& body, std::optional<std::uint32_t> owner_uid) {
  const std::string line = proto::event_line(event, body);
  std::vector<int> fds;
  for (auto& [fd, c] : clients_) {
    if (!c.subscribed) continue;
    if (owner_uid && c.role != Role::kAdmin && c.uid != *owner_uid) continue;
    fds.push_back(fd);
  }
  for (const int fd : fds) {
    auto it = clients_.find(fd);
    if (it != clients_.end()) send(it->second, line);
  }
}

void Service::on_housekeeping() {
  (void)housekeeping_->consume();
  const auto now = Clock::now();
  std::vector<int> idle;
  int slow = 0;
  for (const auto& [fd, c] : clients_) {
    const double idle_s = std::chrono::duration<double>(now - c.last_activity).count();
    const double line_s = std::chrono::duration<double>(now - c.line_started).count();
    if (!c.subscribed && idle_s > cfg_.client_idle_timeout_s) {
      idle.push_back(fd);
    } else if (!c.in.empty() && line_s > cfg_.client_request_timeout_s) {
      idle.push_back(fd);  // a request trickling in (a byte a second) would hold its slot for ever
      ++slow;
    }
  }
  if (slow > 0) log(LogLevel::kNotice, "closed %d client(s) whose request did not end within %.0f s", slow, cfg_.client_request_timeout_s);
  for (const int fd : idle) close_client(fd);
}

void Service::on_watchdog() {
  (void)watchdog_->consume();
  // The loop is alive (this runs); the worker is alive if it answered the last ping.
  if (heartbeat_seen_) {
    notifier_.notify("WATCHDOG=1");
    heartbeat_seen_ = false;
    worker_silent_logged_ = false;
    (void)worker_.ping();
  } else if (!worker_silent_logged_) {
    worker_silent_logged_ = true;
    log(LogLevel::kError, "the scan worker does not answer: the watchdog is no longer fed (systemd restarts the daemon)");
  }
}

void Service::on_frame_timer() {
  const std::uint64_t ticks = frame_timer_->consume();
  if (ticks == 0 || !scan_ || scan_->source_ended) return;
  if (state_ != State::kWaitingForHead && state_ != State::kCapturing) return;
  // Paced like the sensor: one frame per tick; a frame that finds no free buffer is dropped.
  feed_frames(static_cast<int>(std::min<std::uint64_t>(ticks, 1000)));
}

void Service::feed_frames(int max_frames) {
  for (int k = 0; k < max_frames && scan_ && !scan_->source_ended; ++k) {
    const bool have_slot = !free_slots_.empty();
    const int slot = have_slot ? free_slots_.back() : -1;
    // Without a free buffer the frame is still read (the sensor does not wait), into the
    // spare buffer, and dropped.
    std::span<std::uint16_t> dst = have_slot ? ring_.slot(slot) : ring_.spare();
    auto meta = scan_->source->read(dst);
    if (!meta) {
      log(LogLevel::kError, "scan %lld: sensor: %s", static_cast<long long>(scan_->job.attempt), meta.error().message.c_str());
      end_scan_source();
      worker_.stop_scan(StopReason::kSensorLost);
      set_state(State::kProcessing);
      return;
    }
    if (!meta->has_value()) {
      end_scan_source();
      (void)worker_.end_of_stream();
      set_state(State::kProcessing);
      return;
    }
    ++scan_->frames_read;
    if (!have_slot) {
      ++scan_->frames_dropped;
      ++frames_dropped_total_;
      continue;
    }
    free_slots_.pop_back();
    if (!worker_.submit_frame(slot, (*meta)->time_s)) {  // cannot happen: the queue holds every slot
      free_slots_.push_back(slot);
      ++scan_->frames_dropped;
      ++frames_dropped_total_;
      continue;
    }
    ++scan_->in_flight;
  }
}

void Service::end_scan_source() {
  if (!scan_) return;
  scan_->source_ended = true;
  (void)frame_timer_->disarm();
  (void)head_timer_->disarm();
  if (sensor_timeout_) (void)sensor_timeout_->disarm();
  if (DepthSource* live = sensor_.live_source(); live != nullptr) live->stop_stream();
  sensor_.end_scan();
  scan_->source = nullptr;
}

void Service::watch_sensor() {
  DepthSource* src = sensor_.live_source();
  if (src == nullptr || watched_sensor_fd_ >= 0) return;
  if (loop_.add(src->poll_fd(), EPOLLIN, [this](std::uint32_t) { on_sensor(); })) {
    watched_sensor_fd_ = src->poll_fd();
    log(LogLevel::kInfo, "sensor: %s (%s)", src->info().source.c_str(), src->info().model.c_str());
  }
}

void Service::on_sensor_retry() {
  (void)sensor_retry_->consume();
  if (sensor_.available()) return;
  const std::string before = sensor_.last_error();
  if (sensor_.try_open()) {
    log(LogLevel::kNotice, "the sensor is back");
    watch_sensor();
    show_leds(base_led_state());
  } else if (sensor_.last_error() != before) {
    log(LogLevel::kWarning, "no sensor (%s)", sensor_.last_error().c_str());  // e.g. auto found one it cannot take
  }
}

// libusb's hot-plug events: a sensor's USB device arrived (open it in half a second, when its
// interfaces have settled: a Kinect enumerates its camera and motor one after the other) or left
// (said; the source itself reports the loss: libfreenect's error, OpenNI2's callback, or no frame
// for sensor_timeout_s).
void Service::on_usb_hotplug() {
  const UsbHotplugEvents e = hotplug_->dispatch();
  if (e.arrived > 0) {
    log(LogLevel::kNotice, "USB: a depth sensor was plugged in (%04x:%04x)", e.last_vendor, e.last_product);
    if (!sensor_.available()) (void)sensor_retry_->arm(500, 3000);
  }
  if (e.left > 0) log(LogLevel::kNotice, "USB: a depth sensor was unplugged (%04x:%04x)", e.last_vendor, e.last_product);
}

void Service::sensor_lost(const std::string& why) {
  if (watched_sensor_fd_ >= 0) loop_.remove(watched_sensor_fd_);
  watched_sensor_fd_ = -1;
  (void)sensor_timeout_->disarm();
  log(LogLevel::kWarning, "%s", why.c_str());
  if (scan_ && !scan_->source_ended) {
    end_scan_source();
    worker_.stop_scan(StopReason::kSensorLost);
    set_state(State::kProcessing);
  }
  sensor_.lost(why);
  show_leds(base_led_state());
}

// A live sensor's frames: while a scan captures, into free ring slots for the worker (none free:
// read into the spare and dropped, counted); otherwise read and discarded so that the sensor's
// own ring stays fresh. Bounded per wake-up.
void Service::on_sensor() {
  for (int k = 0; k < 16; ++k) {
    DepthSource* src = sensor_.live_source();
    if (src == nullptr) return;
    const bool capturing = scan_ && !scan_->source_ended && (state_ == State::kWaitingForHead || state_ == State::kCapturing);
    const bool have_slot = capturing && !free_slots_.empty();
    const int slot = have_slot ? free_slots_.back() : -1;
    auto meta = src->read(have_slot ? ring_.slot(slot) : ring_.spare());
    if (!meta) return sensor_lost(meta.error().message);
    if (!meta->has_value()) return;
    if (!capturing) continue;
    ++scan_->frames_read;
    (void)sensor_timeout_->arm(static_cast<std::int64_t>(cfg_.sensor_timeout_s * 1000.0), 0);
    if (!have_slot || !worker_.submit_frame(slot, (*meta)->time_s)) {
      ++scan_->frames_dropped;
      ++frames_dropped_total_;
      continue;
    }
    free_slots_.pop_back();
    ++scan_->in_flight;
  }
}

LedState Service::base_led_state() const noexcept {
  switch (state_) {
    case State::kIdle: return sensor_.available() ? LedState::kIdle : LedState::kSensorMissing;
    case State::kWaitingForHead: return LedState::kWaitingForFace;
    case State::kCapturing: return capture_hint_.shown();
    case State::kProcessing: return LedState::kProcessing;
  }
  return LedState::kError;
}

void Service::show_leds(LedState s) {
  if (!led_timer_) return;  // before attach()
  const std::int64_t now = led_clock_ms();
  after_led_update(led_controller_.show(s, now), now);
}

void Service::on_led_timer() {
  if (led_timer_->consume() == 0) return;
  const std::int64_t now = led_clock_ms();
  after_led_update(led_controller_.tick(now), now);
}

void Service::after_led_update(const Result<LedTick>& t, std::int64_t now_ms) {
  if (!t) {
    log(LogLevel::kWarning, "leds: %s; degraded, running without LEDs", t.error().message.c_str());
    leds_.degraded = t.error();
    (void)led_timer_->disarm();
    return;
  }
  if (t->next_ms) {
    (void)led_timer_->arm(std::max<std::int64_t>(1, *t->next_ms - now_ms), 0);
  } else {
    (void)led_timer_->disarm();
  }
}

void Service::on_worker() {
  (void)worker_wake_.consume();
  WorkerEvent e;
  while (worker_.poll(e)) {
    switch (e.type) {
      case WorkerEvent::Type::kHeartbeat:
        heartbeat_seen_ = true;
        break;
      case WorkerEvent::Type::kFrameDone:
        free_slots_.push_back(e.slot);
        if (!scan_) break;
        --scan_->in_flight;
        if (e.fused && state_ == State::kWaitingForHead) {
          (void)head_timer_->disarm();
          set_state(State::kCapturing);
        }
        if (e.processed && state_ == State::kCapturing) {
          CaptureView view;
          if (e.pose_valid) view.head_distance_m = e.head_distance_m;
          (void)capture_hint_.update(view, led_clock_ms());
          show_leds(base_led_state());
        }
        if (!sensor_.is_live() && cfg_.replay_rate_hz <= 0 && (state_ == State::kWaitingForHead || state_ == State::kCapturing)) feed_frames(1);
        break;
      case WorkerEvent::Type::kCaptureComplete:
        if (!scan_) break;
        if (!scan_->source_ended) end_scan_source();
        set_state(State::kProcessing);
        break;
      case WorkerEvent::Type::kScanFinished: {
        ++scans_finished_;
        ojson body;
        body["attempt"] = e.attempt;
        body["outcome"] = storage::outcome_name(e.outcome);
        if (!e.reason.empty()) body["reason"] = e.reason;
        body["after_last_frame_ms"] = e.after_last_frame_ms;
        std::uint32_t owner = 0;
        if (scan_) {
          owner = scan_->owner_uid;
          body["user_id"] = scan_->job.user.value;
          body["frames_read"] = scan_->frames_read;
          std::uint64_t ring_drops = 0;
          if (DepthSource* live = sensor_.live_source(); live != nullptr) {
            ring_drops = live->frames_dropped() - scan_->ring_dropped_at_start;
            frames_dropped_total_ += ring_drops;
          }
          body["frames_dropped"] = static_cast<std::uint64_t>(scan_->frames_dropped) + ring_drops;
        }
        if (e.scan.value != 0) {
          body["scan_id"] = e.scan.value;
          auto s = store_.get_scan(e.scan);
          if (s && *s) body["scan"] = scan_json(**s);
        }
        if (after_last_frame_ms_.size() < kMaxProfileScans) {
          after_last_frame_ms_.push_back(e.after_last_frame_ms);
          rss_after_scan_kib_.push_back(memory_use().rss_kib);
        }
        log(LogLevel::kInfo, "scan %lld: %s%s%s (%.0f ms after the last frame)", static_cast<long long>(e.attempt),
            storage::outcome_name(e.outcome), e.reason.empty() ? "" : ": ", e.reason.c_str(), e.after_last_frame_ms);
        // Frames still coming back after this (queued after the capture was complete) only free
        // their slots.
        const std::optional<std::uint32_t> who = owner;
        scan_.reset();
        switch (e.outcome) {  // over the base state for its hold time
          case storage::ScanOutcome::kStored: show_leds(LedState::kDone); break;
          case storage::ScanOutcome::kRefused:
          case storage::ScanOutcome::kTimeout: show_leds(LedState::kNotTrusted); break;  // no face, or not trusted: scan again
          case storage::ScanOutcome::kFailed: show_leds(LedState::kError); break;
          case storage::ScanOutcome::kCancelled:
          case storage::ScanOutcome::kSensorLost: break;  // idle, or sensor_missing: the base state says it
        }
        set_state(State::kIdle);
        broadcast_event("scan", body, who);
        break;
      }
    }
  }
}

void Service::shutdown() {
  if (stopping_) return;
  stopping_ = true;
  notifier_.notify("STOPPING=1\nSTATUS=stopping");
  if (scan_) {
    log(LogLevel::kNotice, "stopping: scan %lld abandoned (no measurement of it is stored)", static_cast<long long>(scan_->job.attempt));
    end_scan_source();
    worker_.stop_scan(StopReason::kShutdown);
  }
  loop_.stop();
}

Result<storage::User> Service::visible_user(const Client& c, const proto::UserRef& ref) {
  Result<std::optional<storage::User>> u = std::holds_alternative<std::int64_t>(ref)
                                               ? store_.get_user(storage::UserId{std::get<std::int64_t>(ref)})
                                               : store_.find_user(std::get<std::string>(ref));
  if (!u) return std::move(u).error();
  // Someone else's user is "not found" to a non-admin: its existence is not revealed.
  if (!*u || (c.role != Role::kAdmin && (*u)->owner_uid != c.uid)) {
    return make_error(ErrorCode::kNotFound, std::holds_alternative<std::int64_t>(ref)
                                                ? "no user " + std::to_string(std::get<std::int64_t>(ref))
                                                : "no user named '" + std::get<std::string>(ref) + "'");
  }
  return std::move(**u);
}

ojson Service::scan_json(const storage::Scan& s) const {
  ojson j;
  j["id"] = s.id.value;
  j["user_id"] = s.user.value;
  j["time_ms"] = s.time_ms;
  j["time"] = iso_time(s.time_ms);
  j["outcome"] = storage::outcome_name(s.outcome);
  j["trusted"] = s.trusted;
  if (!s.reason.empty()) j["reason"] = s.reason;
  j["sensor"] = {{"model", s.sensor_model}, {"serial", s.sensor_serial}};
  j["software_version"] = s.software_version;
  j["shape_model_sha256"] = s.shape_model_sha256;
  j["pose_model_sha256"] = s.pose_model_sha256;
  if (!s.mesh_sha256.empty()) j["mesh_sha256"] = s.mesh_sha256;
  if (!s.landmarks_sha256.empty()) j["landmarks_sha256"] = s.landmarks_sha256;
  // The stored result: for a stored scan the keys of `facemorph scan --json` (the measurements,
  // landmarks_fitted, quality).
  const ojson stored = ojson::parse(s.quality_json, nullptr, false);
  if (stored.is_object()) {
    for (auto it = stored.begin(); it != stored.end(); ++it) {
      if (!j.contains(it.key())) j[it.key()] = it.value();
    }
  }
  return j;
}

std::string Service::op_status(const Client& c, const proto::Request& r) {
  const MemoryUse mem = memory_use();
  ojson j;
  j["state"] = state_name(state_);
  j["version"] = info_.version;
  j["uptime_s"] = std::chrono::duration<double>(Clock::now() - started_).count();
  const SensorInfo& si = sensor_.info();
  // What is plugged in (a live sensor's model and serial or URI, a recording's path), else the
  // format the daemon expects.
  const DepthSource* live = static_cast<const SensorManager&>(sensor_).live_source();
  const SensorInfo& seen = live != nullptr ? live->info() : si;
  j["sensor"] = {{"spec", sensor_.spec()},
                 {"library", sensor_.library()},
                 {"model", seen.model},
                 {"serial", seen.source},
                 {"encoding", depth_encoding_name(si.encoding)},
                 {"width", si.intrinsics.width},
                 {"height", si.intrinsics.height},
                 {"fx", si.intrinsics.fx},
                 {"fy", si.intrinsics.fy},
                 {"cx", si.intrinsics.cx},
                 {"cy", si.intrinsics.cy},
                 {"intrinsics_source", si.intrinsics_source},
                 {"library_version", or_null(seen.library_version)},
                 {"firmware", or_null(seen.firmware)},
                 {"driver_version", or_null(seen.driver_version)},
                 {"live", sensor_.is_live()},
                 {"available", sensor_.available()}};
  if (!sensor_.available()) j["sensor"]["last_error"] = sensor_.last_error();
  if (sensor_.is_live()) {
    ojson hp{{"monitor", hotplug_state_}};
    if (hotplug_) hp.update({{"arrived", hotplug_->total().arrived}, {"left", hotplug_->total().left}});
    j["sensor"]["hotplug"] = std::move(hp);
  }
  if (sensor_.is_auto()) {
    // What auto found: the device taken (the last one, after a loss) and the last enumeration.
    const auto device_json = [](const SeenDevice& d) {
      ojson o{{"library", library_name(d.library)}, {"model", d.model}, {"id", d.id}};
      if (d.library == SeenDevice::Library::kFreenect) o["index"] = d.index;
      if (d.usb_vendor_id != 0 || d.usb_product_id != 0) {
        char usb[16];
        std::snprintf(usb, sizeof usb, "%04x:%04x", d.usb_vendor_id, d.usb_product_id);
        o["usb"] = usb;
      }
      return o;
    };
    ojson a{{"preferred", sensor_.auto_preferred()}, {"devices_seen", sensor_.auto_seen_total()}};
    a["chosen"] = sensor_.auto_chosen() ? device_json(*sensor_.auto_chosen()) : ojson(nullptr);
    a["devices"] = ojson::array();
    for (const SeenDevice& d : sensor_.auto_seen()) a["devices"].push_back(device_json(d));
    j["sensor"]["auto"] = std::move(a);
  }
  if (si.gravity_cam) {
    constexpr double kDeg = 180.0 / 3.14159265358979323846;
    const Vec3& g = *si.gravity_cam;
    j["sensor"]["tilt_deg"] = {{"pitch", std::atan2(-g.z(), g.y()) * kDeg}, {"roll", std::atan2(g.x(), g.y()) * kDeg}};
  }
  if (scan_) {
    ojson s{{"attempt", scan_->job.attempt}, {"frames_read", scan_->frames_read}, {"frames_dropped", scan_->frames_dropped}};
    if (c.role == Role::kAdmin || c.uid == scan_->owner_uid) s["user_id"] = scan_->job.user.value;
    j["scan"] = s;
  }
  j["leds"] = {{"backend", leds_.leds->describe()},
               {"state", led_controller_.shown() ? led_state_name(*led_controller_.shown()) : "none"}};
  if (leds_.degraded) j["leds"]["degraded"] = leds_.degraded->message;
  j["scans_finished"] = scans_finished_;
  j["frames_dropped_total"] = frames_dropped_total_;
  j["memory"] = {{"vm_rss_kib", mem.rss_kib}, {"vm_hwm_kib", mem.hwm_kib}};
  const std::int64_t free = state_free_bytes();
  j["storage"] = {{"free_bytes", free},
                  {"min_free_bytes", static_cast<std::int64_t>(cfg_.state_min_free_mb) * 1024 * 1024},
                  {"low", state_space_low(free)}};
  j["clients"] = clients_.size();
  j["clients_refused"] = clients_refused_;
  j["log_suppressed"] = log_suppressed_total();
  j["models"] = {{"shape", {{"path", info_.shape_model_path}, {"sha256", info_.shape_model_sha256}}},
                 {"pose", {{"path", info_.pose_model_path}, {"sha256", info_.pose_model_sha256}}}};
  j["peer"] = {{"uid", c.uid}, {"role", c.role == Role::kAdmin ? "admin" : "user"}};
  return proto::ok_reply(r.id, j);
}

std::string Service::op_user_add(const Client& c, const proto::Request& r) {
  storage::NewUser u;
  u.display_name = *r.name;
  u.owner_uid = c.uid;
  if (r.owner_uid) {
    if (c.role != Role::kAdmin) return refuse(c, r, "only an admin may enrol a user for someone else");
    u.owner_uid = static_cast<std::uint32_t>(*r.owner_uid);
  }
  u.sex = r.sex;
  if (r.birth_year) u.birth_year = static_cast<int>(*r.birth_year);
  u.height_m = r.height_m;
  auto existing = store_.find_user(u.display_name);
  if (!existing) return proto::error_reply(r.id, Code::kStorage, existing.error().message);
  if (*existing) return proto::error_reply(r.id, Code::kConflict, "a user named '" + u.display_name + "' exists");
  auto id = store_.add_user(u);
  if (!id) return proto::error_reply(r.id, code_for(id.error()), id.error().message);
  log(LogLevel::kInfo, "user %lld added by uid %u", static_cast<long long>(id->value), static_cast<unsigned>(c.uid));
  return proto::ok_reply(r.id, ojson{{"user_id", id->value}});
}

std::string Service::op_user_list(const Client& c, const proto::Request& r) {
  auto users = store_.list_users(c.role == Role::kAdmin ? std::nullopt : std::optional<std::uint32_t>(c.uid));
  if (!users) return proto::error_reply(r.id, Code::kStorage, users.error().message);
  ojson list = ojson::array();
  for (const storage::User& u : *users) list.push_back(user_json(u));
  return proto::ok_reply(r.id, ojson{{"users", list}});
}

std::string Service::op_user_get(const Client& c, const proto::Request& r) {
  auto u = visible_user(c, *r.user);
  if (!u) return proto::error_reply(r.id, code_for(u.error()), u.error().message);
  return proto::ok_reply(r.id, ojson{{"user", user_json(*u)}});
}

std::string Service::op_user_delete(const Client& c, const proto::Request& r) {
  if (c.role != Role::kAdmin) return refuse(c, r, "only an admin may delete a user");
  auto u = visible_user(c, *r.user);
  if (!u) return proto::error_reply(r.id, code_for(u.error()), u.error().message);
  if (scan_ && scan_->job.user == u->id) return proto::error_reply(r.id, Code::kBusy, "the user is being scanned");
  auto d = store_.delete_user(u->id);
  if (!d) return proto::error_reply(r.id, Code::kStorage, d.error().message);
  log(LogLevel::kInfo, "user %lld deleted by uid %u", static_cast<long long>(u->id.value), static_cast<unsigned>(c.uid));
  return proto::ok_reply(r.id, ojson{{"deleted", *d}, {"user_id", u->id.value}});
}

// Free bytes in the state directory (statvfs: what an unprivileged writer may use); -1 if unknown.
std::int64_t Service::state_free_bytes() const {
  struct statvfs v {};
  if (::statvfs(cfg_.state_dir.c_str(), &v) != 0) return -1;
  return static_cast<std::int64_t>(v.f_bavail) * static_cast<std::int64_t>(v.f_frsize);
}

bool Service::state_space_low(std::int64_t free_bytes) const {
  return free_bytes >= 0 && free_bytes < static_cast<std::int64_t>(cfg_.state_min_free_mb) * 1024 * 1024;
}

std::string Service::op_scan_start(const Client& c, const proto::Request& r) {
  auto u = visible_user(c, *r.user);
  if (!u) return proto::error_reply(r.id, code_for(u.error()), u.error().message);
  if (const std::int64_t free = state_free_bytes(); state_space_low(free)) {
    return proto::error_reply(r.id, Code::kStorage,
                              "the state directory has " + std::to_string(free >> 20) + " MiB free, less than state_min_free_mb (" +
                                  std::to_string(cfg_.state_min_free_mb) + "): no new scan until space is freed");
  }
  if (stopping_) return proto::error_reply(r.id, Code::kBusy, "the daemon is stopping");
  if (scan_ || state_ != State::kIdle) return proto::error_reply(r.id, Code::kBusy, std::string("a scan is in progress (") + state_name(state_) + ")");
  if (static_cast<int>(free_slots_.size()) != ring_.slots()) {
    return proto::error_reply(r.id, Code::kBusy, "the last scan's frames are still being returned; try again");
  }
  auto src = sensor_.begin_scan();
  if (!src) return proto::error_reply(r.id, Code::kNoSensor, src.error().message);
  ActiveScan s;
  s.job.attempt = next_attempt_++;
  s.job.user = u->id;
  s.job.time_ms = unix_ms_now();
  s.job.sensor = (*src)->info();
  s.job.software_version = info_.version;
  s.job.shape_model_sha256 = info_.shape_model_sha256;
  s.job.pose_model_sha256 = info_.pose_model_sha256;
  s.owner_uid = u->owner_uid;
  s.started_by = c.uid;
  s.source = *src;
  if (!worker_.begin_scan(s.job)) {
    sensor_.end_scan();
    return proto::error_reply(r.id, Code::kBusy, "the scan worker is not ready");
  }
  scan_ = std::move(s);
  log(LogLevel::kInfo, "scan %lld: user %lld, waiting for a head", static_cast<long long>(scan_->job.attempt),
      static_cast<long long>(u->id.value));
  set_state(State::kWaitingForHead);
  (void)head_timer_->arm(static_cast<std::int64_t>(cfg_.head_wait_s * 1000.0), 0);
  if (sensor_.is_live()) {
    if (auto st = (*src)->start_stream(); !st) {
      sensor_lost("sensor lost: " + st.error().message);
      return proto::error_reply(r.id, Code::kNoSensor, st.error().message);
    }
    scan_->ring_dropped_at_start = (*src)->frames_dropped();
    (void)sensor_timeout_->arm(static_cast<std::int64_t>(cfg_.sensor_timeout_s * 1000.0), 0);  // frames come on_sensor()
  } else if (cfg_.replay_rate_hz > 0) {
    const auto period_ms = std::max<std::int64_t>(1, static_cast<std::int64_t>(1000.0 / cfg_.replay_rate_hz));
    (void)frame_timer_->arm(period_ms, period_ms);
  } else {
    feed_frames(ring_.slots());
  }
  return proto::ok_reply(r.id, ojson{{"attempt", scan_ ? scan_->job.attempt : 0}, {"user_id", u->id.value}, {"state", state_name(state_)}});
}

std::string Service::op_scan_cancel(const Client& c, const proto::Request& r) {
  if (!scan_) return proto::ok_reply(r.id, ojson{{"cancelled", false}});
  if (c.role != Role::kAdmin && c.uid != scan_->started_by) {
    return refuse(c, r, "only who started the scan, or an admin, may cancel it");
  }
  const std::int64_t attempt = scan_->job.attempt;
  end_scan_source();
  worker_.stop_scan(StopReason::kCancelled);
  set_state(State::kProcessing);
  return proto::ok_reply(r.id, ojson{{"cancelled", true}, {"attempt", attempt}});
}

std::string Service::op_scan_get(const Client& c, const proto::Request& r) {
  auto s = store_.get_scan(storage::ScanId{*r.scan});
  if (!s) return proto::error_reply(r.id, Code::kStorage, s.error().message);
  if (*s) {
    auto u = visible_user(c, proto::UserRef((*s)->user.value));
    if (u) return proto::ok_reply(r.id, ojson{{"scan", scan_json(**s)}});
  }
  return proto::error_reply(r.id, Code::kNotFound, "no scan " + std::to_string(*r.scan));
}

std::string Service::op_history(const Client& c, const proto::Request& r) {
  auto u = visible_user(c, *r.user);
  if (!u) return proto::error_reply(r.id, code_for(u.error()), u.error().message);
  const std::int64_t from = r.from_ms.value_or(0), to = r.to_ms.value_or(std::numeric_limits<std::int64_t>::max());
  auto scans = store_.list_scans(u->id, from, to, !r.attempts);
  if (!scans) return proto::error_reply(r.id, Code::kStorage, scans.error().message);
  auto refs = store_.list_references(u->id, from, to);
  if (!refs) return proto::error_reply(r.id, Code::kStorage, refs.error().message);
  ojson list = ojson::array(), rlist = ojson::array();
  for (const storage::Scan& s : *scans) list.push_back(scan_json(s));
  for (const storage::Reference& x : *refs) rlist.push_back(reference_json(x));
  return proto::ok_reply(r.id, ojson{{"user", user_json(*u)}, {"scans", list}, {"references", rlist}});
}

std::string Service::op_reference_add(const Client& c, const proto::Request& r) {
  auto u = visible_user(c, *r.user);
  if (!u) return proto::error_reply(r.id, code_for(u.error()), u.error().message);
  storage::Reference ref;
  ref.time_ms = r.time_ms.value_or(unix_ms_now());
  ref.kind = *r.kind;
  ref.value = *r.value;
  ref.unit = *r.unit;
  auto id = store_.add_reference(u->id, ref);
  if (!id) return proto::error_reply(r.id, code_for(id.error()), id.error().message);
  return proto::ok_reply(r.id, ojson{{"reference_id", *id}, {"user_id", u->id.value}});
}

std::string Service::op_backup(const Client& c, const proto::Request& r) {
  if (c.role != Role::kAdmin) return refuse(c, r, "only an admin may back up the database");
  const std::int64_t now = unix_ms_now();
  std::string stamp = iso_time(now);
  std::replace(stamp.begin(), stamp.end(), ':', '-');
  const std::filesystem::path dest =
      std::filesystem::path(cfg_.state_dir) / "backups" / ("facemorph-" + stamp + "-" + std::to_string(now % 1000) + ".db");
  auto bytes = store_.backup_to(dest);
  if (!bytes) return proto::error_reply(r.id, Code::kStorage, bytes.error().message);
  log(LogLevel::kInfo, "backup written: %s (%llu bytes)", dest.c_str(), static_cast<unsigned long long>(*bytes));
  return proto::ok_reply(r.id, ojson{{"path", dest.string()}, {"bytes", *bytes}});
}

nlohmann::ordered_json Service::profile() const {
  const MemoryUse mem = memory_use();
  ojson j;
  j["scans_finished"] = scans_finished_;
  j["frames_dropped_total"] = frames_dropped_total_;
  j["vm_rss_kib"] = mem.rss_kib;
  j["vm_hwm_kib"] = mem.hwm_kib;
  j["after_last_frame_ms"] = after_last_frame_ms_;
  j["rss_after_scan_kib"] = rss_after_scan_kib_;
  return j;
}

}  // namespace fm::daemon
