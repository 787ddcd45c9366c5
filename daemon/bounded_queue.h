// A fixed-capacity FIFO between two threads (the event loop and the scan worker). Storage is
// allocated once at construction; try_push never blocks (the loop must not), pop blocks (the
// worker waits for work). Mutex + condition variable: messages are few (a frame every 33 ms),
// so a lock-free ring would buy nothing measurable.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <mutex>
#include <optional>
#include <vector>

namespace fm::daemon {

template <typename T>
class BoundedQueue {
 public:
  explicit BoundedQueue(std::size_t capacity) : items_(capacity) {}

  // false when full (the caller counts or drops; nothing grows).
  bool try_push(T item) {
    {
      std::lock_guard lock(mu_);
      if (count_ == items_.size()) return false;
      items_[(head_ + count_) % items_.size()] = std::move(item);
      ++count_;
    }
    cv_.notify_one();
    return true;
  }
  // Waits while full (the worker's replies: the loop always drains them).
  void push(T item) {
    std::unique_lock lock(mu_);
    space_.wait(lock, [&] { return count_ < items_.size(); });
    items_[(head_ + count_) % items_.size()] = std::move(item);
    ++count_;
    lock.unlock();
    cv_.notify_one();
  }
  std::optional<T> try_pop() {
    std::lock_guard lock(mu_);
    return take();
  }
  T pop() {
    std::unique_lock lock(mu_);
    cv_.wait(lock, [&] { return count_ > 0; });
    return *take();
  }

 private:
  std::optional<T> take() {
    if (count_ == 0) return std::nullopt;
    std::optional<T> out(std::move(items_[head_]));
    head_ = (head_ + 1) % items_.size();
    --count_;
    space_.notify_one();
    return out;
  }

  std::mutex mu_;
  std::condition_variable cv_, space_;
  std::vector<T> items_;
  std::size_t head_ = 0, count_ = 0;
};

}  // namespace fm::daemon
