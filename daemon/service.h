// The appliance's one composition (STYLE G14): the socket and its clients, the scan state
// machine, the sensor feed, the store (the loop's own connection) and the worker, all driven by
// one EventLoop. The only class that sees all of them; it holds no algorithm.
//
// States: idle -> waiting_for_head (scan.start; frames flow, nothing fused yet) -> capturing
// (the first frame fused) -> processing (the worker's post-capture work; the socket keeps
// answering) -> idle. Cancel, head timeout, the sensor's end and an untrusted scan end a scan
// with a reason and no stored measurement (the attempt itself is stored with its reason).
//
// Authorization from SO_PEERCRED / SO_PEERGROUPS: root, the daemon's own uid and members of
// admin_group may do everything; members of user_group may enrol, scan and enter reference
// values, and see only the users whose owner uid is theirs; anyone else is refused.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "daemon/config.h"
#include "daemon/event_loop.h"
#include "daemon/protocol.h"
#include "daemon/sd_notify.h"
#include "daemon/sensor.h"
#include "daemon/worker.h"
#include "drivers/depth/usb_hotplug.h"
#include "drivers/leds/capture_hint.h"
#include "drivers/leds/led_config.h"
#include "drivers/leds/led_controller.h"
#include "storage/measurement_store.h"

namespace fm::daemon {

enum class Role : std::uint8_t { kNone, kUser, kAdmin };

struct ServiceIdentity {        // resolved once at start from the configuration
  gid_t user_gid = static_cast<gid_t>(-1);   // -1: no such group
  gid_t admin_gid = static_cast<gid_t>(-1);
  uid_t daemon_uid = 0;
};

struct ServiceInfo {            // what status reports about the build and its models
  std::string version;
  std::string shape_model_path, shape_model_sha256;
  std::string pose_model_path, pose_model_sha256;
};

class Service {
 public:
  // `listen_fd`: a bound, listening Unix stream socket (owned from here on).
  Service(const DaemonConfig& cfg, const ServiceIdentity& id, const ServiceInfo& info, EventLoop& loop,
          storage::MeasurementStore store, SensorManager sensor, OpenedLeds leds, Worker& worker, FrameRing& ring, EventFd& worker_wake,
          const Notifier& notifier, int listen_fd);
  ~Service();
  Service(const Service&) = delete;
  Service& operator=(const Service&) = delete;

  // Registers the descriptors and timers with the loop. watchdog_usec: 0 = none.
  Status attach(std::uint64_t watchdog_usec);
  // SIGTERM/SIGINT: abandon a scan in progress (never half-stored), STOPPING=1, stop the loop.
  void shutdown();
  // The profile report (facemorphd profile_json): memory, per-scan latency, drops.
  nlohmann::ordered_json profile() const;

 private:
  enum class State : std::uint8_t { kIdle, kWaitingForHead, kCapturing, kProcessing };
  struct Client {
    int fd = -1;
    uid_t uid = 0;
    gid_t gid = 0;
    std::vector<gid_t> groups;
    Role role = Role::kNone;
    std::string in, out;
    std::chrono::steady_clock::time_point last_activity;
    std::chrono::steady_clock::time_point line_started;  // when `in` (a request not yet ended) began
    bool subscribed = false;
  };
  struct ActiveScan {
    ScanJob job;
    std::uint32_t owner_uid = 0;  // of the scanned user (who may see its events)
    uid_t started_by = 0;
    DepthSource* source = nullptr;
    bool source_ended = false;
    int in_flight = 0;            // frames handed to the worker, not back yet
    int frames_read = 0, frames_dropped = 0;
    std::uint64_t ring_dropped_at_start = 0;  // a live sensor's own drops before this scan
  };

  static const char* state_name(State s) noexcept;
  void set_state(State s);
  void on_accept();
  void on_client(int fd, std::uint32_t events);
  void handle_line(Client& c, std::string_view line);
  std::string handle(Client& c, const proto::Request& r);
  std::string refuse(const Client& c, const proto::Request& r, const std::string& why);
  std::int64_t state_free_bytes() const;
  bool state_space_low(std::int64_t free_bytes) const;
  void send(Client& c, std::string_view bytes);
  void flush(Client& c);
  void close_client(int fd);
  void on_housekeeping();
  void on_watchdog();
  void on_frame_timer();
  void on_sensor();
  void on_sensor_retry();
  void on_usb_hotplug();
  void sensor_lost(const std::string& why);
  void watch_sensor();
  void on_worker();
  // The LEDs: the state the daemon is in (base) or a scan's outcome, shown through the
  // controller; its blinking runs on led_timer_ (one-shot, re-armed for the time the
  // controller asks). A write that fails puts the LEDs in the degraded mode (logged once).
  LedState base_led_state() const noexcept;
  void show_leds(LedState s);
  void on_led_timer();
  void after_led_update(const Result<LedTick>& t, std::int64_t now_ms);
  void feed_frames(int max_frames);
  void end_scan_source();
  void broadcast_event(std::string_view event, const nlohmann::ordered_json& body, std::optional<std::uint32_t> owner_uid);
  Role role_of(uid_t uid, gid_t gid, const std::vector<gid_t>& groups) const;

  // Request handlers (the reply line).
  std::string op_status(const Client& c, const proto::Request& r);
  std::string op_user_add(const Client& c, const proto::Request& r);
  std::string op_user_list(const Client& c, const proto::Request& r);
  std::string op_user_get(const Client& c, const proto::Request& r);
  std::string op_user_delete(const Client& c, const proto::Request& r);
  std::string op_scan_start(const Client& c, const proto::Request& r);
  std::string op_scan_cancel(const Client& c, const proto::Request& r);
  std::string op_scan_get(const Client& c, const proto::Request& r);
  std::string op_history(const Client& c, const proto::Request& r);
  std::string op_reference_add(const Client& c, const proto::Request& r);
  std::string op_backup(const Client& c, const proto::Request& r);
  // The user a request names, if it exists and the client may see it; else the error reply.
  Result<storage::User> visible_user(const Client& c, const proto::UserRef& ref);
  nlohmann::ordered_json scan_json(const storage::Scan& s) const;

  DaemonConfig cfg_;
  ServiceIdentity id_;
  ServiceInfo info_;
  EventLoop& loop_;
  storage::MeasurementStore store_;
  SensorManager sensor_;
  Worker& worker_;
  FrameRing& ring_;
  EventFd& worker_wake_;
  const Notifier& notifier_;
  int listen_fd_ = -1;
  std::optional<TimerFd> housekeeping_, watchdog_, frame_timer_, head_timer_;  // made by attach()
  std::optional<TimerFd> sensor_retry_, sensor_timeout_;  // live sensors: re-open; no frame for sensor_timeout_s
  int watched_sensor_fd_ = -1;
  // Live sensors: libusb's hot-plug (hotplug = on and libusb has it), else only the retry.
  std::unique_ptr<UsbHotplug> hotplug_;
  std::string hotplug_state_ = "off";  // "libusb" | "off" | "unavailable: <why>"
  OpenedLeds leds_;                 // leds_.leds never null (none when degraded)
  LedController led_controller_;    // over *leds_.leds
  CaptureHint capture_hint_;        // per scan: the pose stage's distance -> scanning or a hint
  std::optional<TimerFd> led_timer_;
  std::map<int, Client> clients_;
  std::vector<int> free_slots_;
  State state_ = State::kIdle;
  std::optional<ActiveScan> scan_;
  std::int64_t next_attempt_ = 1;
  bool heartbeat_seen_ = true;
  bool worker_silent_logged_ = false;
  bool stopping_ = false;
  std::chrono::steady_clock::time_point started_;
  std::uint64_t frames_dropped_total_ = 0, scans_finished_ = 0, clients_refused_ = 0;
  // Profile: per finished scan (bounded; the first kMaxProfileScans).
  static constexpr std::size_t kMaxProfileScans = 10000;
  std::vector<double> after_last_frame_ms_;
  std::vector<std::int64_t> rss_after_scan_kib_;
};

// VmRSS and VmHWM of this process (KiB), from /proc/self/status; 0 if unreadable.
struct MemoryUse {
  std::int64_t rss_kib = 0, hwm_kib = 0;
};
MemoryUse memory_use();

}  // namespace fm::daemon
