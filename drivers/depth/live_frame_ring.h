// The hand-over between a vendor library's thread (libfreenect's USB loop, OpenNI2's frame
// listener) and the daemon's event loop (STYLE G11): a fixed ring of a few frames allocated at
// construction, a mutex held only for a copy, and an eventfd the loop's epoll watches. When
// the consumer is late and the ring is full, the oldest frame is overwritten and counted
// (a sensor does not wait), never queued without bound.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "drivers/depth/depth_source.h"

namespace fm {

class LiveFrameRing {
 public:
  // slots >= 2 frames of `samples` values. Errors: kIo (no eventfd).
  static Result<std::unique_ptr<LiveFrameRing>> create(int slots, std::size_t samples);
  ~LiveFrameRing();
  LiveFrameRing(const LiveFrameRing&) = delete;
  LiveFrameRing& operator=(const LiveFrameRing&) = delete;

  // Producer (the vendor thread): `fill` writes the frame into the slot it is given
  // (samples values); the frame gets the steady-clock time of now. Allocates nothing.
  template <typename Fill>
  void push(std::uint32_t timestamp, Fill&& fill) noexcept {
    {
      std::lock_guard lock(mu_);
      if (count_ == slots_.size()) {  // full: the oldest goes
        head_ = (head_ + 1) % slots_.size();
        --count_;
        ++dropped_;
      }
      Slot& s = slots_[(head_ + count_) % slots_.size()];
      fill(std::span<std::uint16_t>(s.samples));
      s.timestamp = timestamp;
      s.time_s = now_s();
      ++count_;
    }
    signal();
  }
  // Producer: the sensor failed or was unplugged; the consumer's next read() reports it.
  void fail(const std::string& why) noexcept;

  // Consumer (the event loop): the oldest frame, nullopt if none waits; an error once fail()ed.
  Result<std::optional<FrameMeta>> pop(std::span<std::uint16_t> out);
  int fd() const noexcept { return efd_; }
  // Drops whatever waits (frames of an earlier stream), uncounted.
  void clear() noexcept;
  std::uint64_t dropped() const noexcept;

 private:
  struct Slot {
    std::vector<std::uint16_t> samples;
    std::uint32_t timestamp = 0;
    double time_s = 0;
  };
  LiveFrameRing(int efd, int slots, std::size_t samples);
  static double now_s() noexcept;
  void signal() noexcept;

  int efd_ = -1;
  mutable std::mutex mu_;
  std::vector<Slot> slots_;
  std::size_t head_ = 0, count_ = 0;
  std::uint64_t dropped_ = 0;
  std::int64_t next_index_ = 0;
  double t0_ = -1.0;
  std::optional<std::string> failed_;
};

}  // namespace fm
