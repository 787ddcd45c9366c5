#include "daemon/worker.h"

#include <malloc.h>
#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>

#include "daemon/log.h"
#include "scan/scan_json.h"
#include "storage/files/landmarks_json.h"
#include "storage/files/ply.h"

namespace fm::daemon {
namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

storage::ScanOutcome outcome_of(StopReason why) {
  switch (why) {
    case StopReason::kCancelled: return storage::ScanOutcome::kCancelled;
    case StopReason::kShutdown: return storage::ScanOutcome::kCancelled;
    case StopReason::kTimeout: return storage::ScanOutcome::kTimeout;
    case StopReason::kSensorLost: return storage::ScanOutcome::kSensorLost;
  }
  return storage::ScanOutcome::kFailed;
}

const char* reason_of(StopReason why) {
  switch (why) {
    case StopReason::kCancelled: return "cancelled by a client";
    case StopReason::kShutdown: return "the daemon was stopped";
    case StopReason::kTimeout: return "no head came into view in time";
    case StopReason::kSensorLost: return "sensor lost";
  }
  return "stopped";
}

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : "; ") + x;
  return s;
}

}  // namespace

FrameRing::FrameRing(int slots, std::size_t samples_per_frame)
    : frames_(static_cast<std::size_t>(slots), std::vector<std::uint16_t>(samples_per_frame, 0)), spare_(samples_per_frame, 0) {}

Worker::Worker(const WorkerConfig& cfg, const scan::ScanConfig& scan_cfg, const scan::ScanModels& models,
               storage::MeasurementStore store, FrameRing& ring, EventFd& wake)
    : cfg_(cfg),
      session_(scan_cfg, models),
      store_(std::move(store)),
      ring_(ring),
      wake_(wake),
      commands_(cfg.queue_capacity),
      events_(cfg.queue_capacity + static_cast<std::size_t>(ring.slots())) {}

Worker::~Worker() {
  if (thread_.joinable()) {
    commands_.push(command(CmdType::kQuit));
    thread_.join();
  }
}

void Worker::start() { thread_ = std::thread([this] { run(); }); }

bool Worker::begin_scan(const ScanJob& job) {
  Command c = command(CmdType::kBegin);
  c.job = std::make_shared<const ScanJob>(job);
  return commands_.try_push(std::move(c));
}

bool Worker::submit_frame(int slot, double time_s) {
  Command c = command(CmdType::kFrame);
  c.slot = slot;
  c.time_s = time_s;
  return commands_.try_push(std::move(c));
}

bool Worker::end_of_stream() { return commands_.try_push(command(CmdType::kEndOfStream)); }

void Worker::stop_scan(StopReason why) {
  stop_why_.store(static_cast<int>(why), std::memory_order_relaxed);
  stop_requested_.store(true, std::memory_order_release);
  Command c = command(CmdType::kStop);
  c.why = why;
  // The queue holds at most ring.slots() frames + one control command: a stop always fits; if it
  // did not, the flag above still stops the work between stages.
  (void)commands_.try_push(std::move(c));
}

bool Worker::ping() { return commands_.try_push(command(CmdType::kPing)); }

bool Worker::poll(WorkerEvent& out) {
  auto e = events_.try_pop();
  if (!e) return false;
  out = std::move(*e);
  return true;
}

bool Worker::stopping() const noexcept { return stop_requested_.load(std::memory_order_acquire); }

void Worker::run() {
  (void)::pthread_setname_np(::pthread_self(), "fm-worker");  // ps, top, gdb and the hang test find it
  // The worker computes, the loop answers: when both want the same core the loop should win,
  // or a reply waits behind a slice of ICP or Poisson. SCHED_BATCH (the worker never preempts
  // the loop on a wake-up) and cfg_.nice added to the daemon's own nice value (the unit runs it
  // at Nice=-5, so the worker is at 0, level with the board's other jobs, and the loop above
  // them). Alone, the worker still has the whole core. Figures: README "Reliability" (50
  // clients on 2 cores). Lowering one's own priority needs no privilege (nice is per thread).
  const sched_param batch{};
  if (const int err = ::pthread_setschedparam(::pthread_self(), SCHED_BATCH, &batch); err != 0) {
    log(LogLevel::kWarning, "worker: SCHED_BATCH: %s; the loop may wait behind the scan pipeline", std::strerror(err));
  }
  errno = 0;
  const int base = ::getpriority(PRIO_PROCESS, 0);  // this thread's, inherited from the loop's
  const int nice = std::min(19, (errno == 0 ? base : 0) + cfg_.nice);
  if (::setpriority(PRIO_PROCESS, static_cast<id_t>(::gettid()), nice) != 0) {
    log(LogLevel::kWarning, "worker: nice %d: %s; the loop may wait behind the scan pipeline", nice, std::strerror(errno));
  }
  for (;;) {
    Command c = commands_.pop();
    heartbeat_.fetch_add(1, std::memory_order_relaxed);
    switch (c.type) {
      case CmdType::kQuit:
        return;
      case CmdType::kPing: {
        WorkerEvent e;
        e.type = WorkerEvent::Type::kHeartbeat;
        events_.push(std::move(e));
        wake_.signal();
        break;
      }
      case CmdType::kBegin:
        job_ = std::move(c.job);
        stop_requested_.store(false, std::memory_order_release);
        session_.start(job_->sensor.gravity_cam);
        capturing_ = true;
        break;
      case CmdType::kFrame:
        on_frame(c);
        break;
      case CmdType::kEndOfStream:
        if (capturing_) finish(true);
        break;
      case CmdType::kStop:
        if (capturing_) stop(c.why);
        break;
    }
  }
}

void Worker::on_frame(const Command& c) {
  WorkerEvent e;
  e.type = WorkerEvent::Type::kFrameDone;
  e.slot = c.slot;
  e.attempt = job_ ? job_->attempt : 0;
  if (capturing_ && !stopping()) {
    const scan::FrameRecord& r = session_.push(ring_.slot(c.slot), c.time_s);
    e.processed = r.index >= 0;
    e.head_found = r.head_found;
    e.fused = r.fused;
    e.pose_valid = r.pose_valid;
    if (r.pose_valid) e.head_distance_m = static_cast<double>(r.T_cam_head.translation().norm());
  }
  e.frames_pushed = session_.frames_pushed();
  e.frames_fused = session_.frames_fused();
  e.frames_since_first_fused = session_.frames_since_first_fused();
  const bool complete = capturing_ && (e.frames_since_first_fused >= cfg_.scan_frames ||
                                       session_.frames_pushed() >= session_.config().max_frames);
  events_.push(std::move(e));
  wake_.signal();
  if (complete) finish(false);
}

void Worker::finish(bool end_of_stream) {
  finish_scan(end_of_stream);
  // The scan's freed temporaries go back to the system, so that months of scans do not creep.
  (void)::malloc_trim(0);
}

void Worker::finish_scan(bool end_of_stream) {
  capturing_ = false;
  if (stopping()) return stop(static_cast<StopReason>(stop_why_.load()));
  const auto t0 = Clock::now();
  {
    WorkerEvent e;
    e.type = WorkerEvent::Type::kCaptureComplete;
    e.attempt = job_->attempt;
    e.frames_pushed = session_.frames_pushed();
    e.frames_fused = session_.frames_fused();
    events_.push(std::move(e));
    wake_.signal();
  }
  log(LogLevel::kInfo, "scan %lld: capture complete (%d frames, %d fused%s), processing", static_cast<long long>(job_->attempt),
      session_.frames_pushed(), session_.frames_fused(), end_of_stream ? ", the sensor's stream ended" : "");
  auto surface = session_.build_surface();
  if (stopping()) return stop(static_cast<StopReason>(stop_why_.load()));
  if (!surface) return record_attempt(storage::ScanOutcome::kRefused, surface.error().message, ms_since(t0));
  const scan::ScanVerdict v = session_.label_and_measure();
  if (stopping()) return stop(static_cast<StopReason>(stop_why_.load()));
  if (!v.trusted) return record_attempt(storage::ScanOutcome::kRefused, "the scan cannot be trusted: " + join(v.reasons), ms_since(t0));

  const scan::FrameSummary frames = session_.frame_summary();
  const MeasurementParams& p = session_.config().measure;
  const FaceMeasurements& m = *v.measurements;
  storage::NewScan s = scan_record(frames);
  s.fit_rms_m = v.fit->rms_m;
  s.fit_inlier_share = v.fit->inlier_share;
  s.trusted = true;
  s.outcome = storage::ScanOutcome::kStored;
  s.quality_json = scan::verdict_to_json(frames, v, p).dump();
  storage::Measurements sm;
  sm.d_eye_m = m.d_eye_m;
  sm.morpho_e_m = m.morpho_e_m;
  sm.morpho_g_m = m.morpho_g_m;
  sm.annuli_m2 = m.annuli_m2;
  sm.ab_m = m.ab.length_m;
  sm.morpho_e = m.morpho_e();
  sm.morpho_g = m.morpho_g();
  sm.annuli = m.annuli();
  sm.ab = m.ab_normalised();
  sm.lambda_nose = p.lambda_nose;
  sm.lambda_chin = p.lambda_chin;
  sm.ab_lowest_below_chin_m = m.ab.path_lowest_below_chin_m;
  sm.geodesic_method = geodesic_method_name(m.geodesic);
  s.measurements = sm;
  storage::ScanFiles files;
  files.mesh_ply = ply_to_bytes(session_.mesh(), PlyFormat::kBinaryLittleEndian);
  files.landmarks_json = landmarks_to_json(v.fit->on_target);
  if (stopping()) return stop(static_cast<StopReason>(stop_why_.load()));
  auto id = store_.save_scan(s, files);
  WorkerEvent e;
  e.type = WorkerEvent::Type::kScanFinished;
  e.attempt = job_->attempt;
  e.after_last_frame_ms = ms_since(t0);
  if (id) {
    e.outcome = storage::ScanOutcome::kStored;
    e.scan = *id;
  } else {
    e.outcome = storage::ScanOutcome::kFailed;
    e.reason = "storage: " + id.error().message;
    log(LogLevel::kError, "scan %lld: %s", static_cast<long long>(job_->attempt), e.reason.c_str());
  }
  events_.push(std::move(e));
  wake_.signal();
}

void Worker::stop(StopReason why) {
  capturing_ = false;
  record_attempt(outcome_of(why), reason_of(why), 0.0);
}

storage::NewScan Worker::scan_record(const scan::FrameSummary& frames) const {
  storage::NewScan s;
  s.user = job_->user;
  s.time_ms = job_->time_ms;
  s.sensor_model = job_->sensor.model;
  s.sensor_serial = job_->sensor.source;
  s.software_version = job_->software_version;
  s.shape_model_sha256 = job_->shape_model_sha256;
  s.pose_model_sha256 = job_->pose_model_sha256;
  s.frames_total = frames.total;
  s.frames_fused = frames.fused;
  return s;
}

void Worker::record_attempt(storage::ScanOutcome outcome, const std::string& reason, double after_ms) {
  const scan::FrameSummary frames = session_.frame_summary();
  storage::NewScan s = scan_record(frames);
  s.trusted = false;
  s.outcome = outcome;
  s.reason = reason;
  s.quality_json = nlohmann::ordered_json{{"frames_total", frames.total}, {"frames_fused", frames.fused}, {"reason", reason}}.dump();
  WorkerEvent e;
  e.type = WorkerEvent::Type::kScanFinished;
  e.attempt = job_->attempt;
  e.outcome = outcome;
  e.reason = reason;
  e.after_last_frame_ms = after_ms;
  auto id = store_.save_scan(s, std::nullopt);  // the attempt is kept with its reason, no measurement
  if (id) {
    e.scan = *id;
  } else {
    log(LogLevel::kWarning, "scan %lld: the attempt could not be recorded: %s", static_cast<long long>(job_->attempt),
        id.error().message.c_str());
  }
  events_.push(std::move(e));
  wake_.signal();
}

}  // namespace fm::daemon
