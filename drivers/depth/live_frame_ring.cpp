#include "drivers/depth/live_frame_ring.h"

#include <sys/eventfd.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>

namespace fm {

Result<std::unique_ptr<LiveFrameRing>> LiveFrameRing::create(int slots, std::size_t samples) {
  const int fd = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (fd < 0) return make_error(ErrorCode::kIo, std::string("eventfd: ") + std::strerror(errno));
  return std::unique_ptr<LiveFrameRing>(new LiveFrameRing(fd, std::max(slots, 2), samples));
}

LiveFrameRing::LiveFrameRing(int efd, int slots, std::size_t samples) : efd_(efd), slots_(static_cast<std::size_t>(slots)) {
  for (Slot& s : slots_) s.samples.assign(samples, 0);
}

LiveFrameRing::~LiveFrameRing() {
  if (efd_ >= 0) ::close(efd_);
}

double LiveFrameRing::now_s() noexcept {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

void LiveFrameRing::signal() noexcept {
  const std::uint64_t one = 1;
  (void)!::write(efd_, &one, sizeof one);
}

void LiveFrameRing::fail(const std::string& why) noexcept {
  {
    std::lock_guard lock(mu_);
    if (!failed_) failed_ = why;
  }
  signal();
}

Result<std::optional<FrameMeta>> LiveFrameRing::pop(std::span<std::uint16_t> out) {
  std::uint64_t drain = 0;
  (void)!::read(efd_, &drain, sizeof drain);
  std::lock_guard lock(mu_);
  if (count_ == 0) {
    if (failed_) return make_error(ErrorCode::kIo, "sensor lost: " + *failed_);
    return std::optional<FrameMeta>{};
  }
  Slot& s = slots_[head_];
  if (out.size() != s.samples.size()) return make_error(ErrorCode::kInvalidArgument, "read buffer does not match the frame size");
  std::copy(s.samples.begin(), s.samples.end(), out.begin());
  head_ = (head_ + 1) % slots_.size();
  --count_;
  if (count_ > 0) signal();  // more waiting: stay readable
  if (t0_ < 0) t0_ = s.time_s;
  FrameMeta m;
  m.index = next_index_++;
  m.source_index = m.index;
  m.time_s = s.time_s - t0_;
  m.timestamp = s.timestamp;
  return std::optional<FrameMeta>{m};
}

void LiveFrameRing::clear() noexcept {
  std::lock_guard lock(mu_);
  head_ = count_ = 0;
  t0_ = -1.0;
}

std::uint64_t LiveFrameRing::dropped() const noexcept {
  std::lock_guard lock(mu_);
  return dropped_;
}

}  // namespace fm
