// The scan worker (STYLE G14): one thread that owns the scan session (reconstruction, meshing,
// landmarks, measurements) and its own store connection. The event loop hands it frames by
// slot of a fixed frame ring and control commands through a bounded queue, and never blocks
// on it; the worker answers through a second bounded queue and an eventfd that wakes the loop.
//
// The worker decides when a capture is complete (scan_frames frames from the first fused one,
// as ScanSession counts them), so that a replayed recording gives exactly the frames
// `facemorph scan` would use; frames that arrive after that are handed back unprocessed.
// Post-capture work (surface, fit, measurements, storing) runs on this thread while the loop
// keeps serving the socket; an abort (cancel, shutdown) is seen between its stages.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include "daemon/bounded_queue.h"
#include "daemon/event_loop.h"
#include "drivers/depth/depth_source.h"
#include "scan/scan_session.h"
#include "storage/measurement_store.h"

namespace fm::daemon {

// Frame buffers shared by the loop (writer) and the worker (reader); a slot belongs to one side
// at a time, handed over by messages. Allocated once.
class FrameRing {
 public:
  FrameRing(int slots, std::size_t samples_per_frame);
  int slots() const noexcept { return static_cast<int>(frames_.size()); }
  std::span<std::uint16_t> slot(int i) noexcept { return frames_[static_cast<std::size_t>(i)]; }
  std::span<const std::uint16_t> slot(int i) const noexcept { return frames_[static_cast<std::size_t>(i)]; }
  // The loop's own buffer for a frame read while every slot is busy (dropped, as a sensor drops).
  std::span<std::uint16_t> spare() noexcept { return spare_; }

 private:
  std::vector<std::vector<std::uint16_t>> frames_;
  std::vector<std::uint16_t> spare_;
};

// Why a scan ended before or instead of its processing.
enum class StopReason : std::uint8_t { kCancelled, kTimeout, kSensorLost, kShutdown };

struct ScanJob {
  std::int64_t attempt = 0;      // the daemon's counter of scan attempts
  storage::UserId user;
  std::int64_t time_ms = 0;      // unix ms of scan.start
  SensorInfo sensor;
  std::string software_version, shape_model_sha256, pose_model_sha256;
};

struct WorkerEvent {
  enum class Type : std::uint8_t { kFrameDone, kCaptureComplete, kScanFinished, kHeartbeat };
  Type type = Type::kFrameDone;
  std::int64_t attempt = 0;
  // kFrameDone: the slot is free again.
  int slot = -1;
  bool processed = false;         // false: arrived after the capture was complete
  bool head_found = false, fused = false;
  // The pose stage's view of this frame (the LEDs' hints): the head's distance from the
  // sensor (|T_cam_head translation|, metres), when the pose finder has a head pose.
  bool pose_valid = false;
  double head_distance_m = 0.0;
  int frames_pushed = 0, frames_fused = 0, frames_since_first_fused = 0;
  // kScanFinished:
  storage::ScanOutcome outcome = storage::ScanOutcome::kFailed;
  storage::ScanId scan;           // 0 when nothing was stored
  std::string reason;
  double after_last_frame_ms = 0; // capture complete -> stored
};

struct WorkerConfig {
  int scan_frames = 150;
  int nice = 5;  // added to the daemon's nice value for the worker thread, SCHED_BATCH: Worker::run
  std::size_t queue_capacity = 32;
};

class Worker {
 public:
  // Builds the session (every scan buffer is allocated here). The store is this thread's own
  // connection. The thread starts with start().
  Worker(const WorkerConfig& cfg, const scan::ScanConfig& scan_cfg, const scan::ScanModels& models,
         storage::MeasurementStore store, FrameRing& ring, EventFd& wake);
  ~Worker();  // quits and joins
  Worker(const Worker&) = delete;
  Worker& operator=(const Worker&) = delete;

  void start();

  // Loop side; never block. false = the command queue is full (cannot happen while the loop
  // keeps at most ring.slots() frames in flight and one control command).
  bool begin_scan(const ScanJob& job);
  bool submit_frame(int slot, double time_s);
  bool end_of_stream();            // the sensor has no more frames (a replay ended)
  void stop_scan(StopReason why);  // also interrupts post-capture work between its stages
  bool ping();                     // the worker answers kHeartbeat (the watchdog's evidence)
  bool poll(WorkerEvent& out);     // the next event, if any

  std::uint64_t heartbeat() const noexcept { return heartbeat_.load(std::memory_order_relaxed); }

 private:
  enum class CmdType : std::uint8_t { kBegin, kFrame, kEndOfStream, kStop, kPing, kQuit };
  struct Command {
    CmdType type = CmdType::kPing;
    int slot = -1;
    double time_s = 0;
    StopReason why = StopReason::kCancelled;
    std::shared_ptr<const ScanJob> job;
  };
  static Command command(CmdType t) {
    Command c;
    c.type = t;
    return c;
  }

  void run();
  void on_frame(const Command& c);
  void finish(bool end_of_stream);
  void finish_scan(bool end_of_stream);
  void stop(StopReason why);
  // What every stored row of this job carries: user, time, sensor, software and model hashes, frames.
  storage::NewScan scan_record(const scan::FrameSummary& frames) const;
  void record_attempt(storage::ScanOutcome outcome, const std::string& reason, double after_ms);
  bool stopping() const noexcept;

  WorkerConfig cfg_;
  scan::ScanSession session_;
  storage::MeasurementStore store_;
  FrameRing& ring_;
  EventFd& wake_;
  BoundedQueue<Command> commands_;
  BoundedQueue<WorkerEvent> events_;
  std::shared_ptr<const ScanJob> job_;
  bool capturing_ = false;
  std::atomic<bool> stop_requested_{false};  // set by stop_scan(), cleared by the next begin
  std::atomic<int> stop_why_{0};
  std::atomic<std::uint64_t> heartbeat_{0};
  std::thread thread_;
};

}  // namespace fm::daemon
