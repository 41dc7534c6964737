// Fixed-capacity ring buffer: node transmit queues, delivery queues and the load window are flat arrays sized
// once, so the bus model does not allocate per frame.
#pragma once

#include <cstddef>
#include <vector>

namespace hapticsim::vbus {

template <typename T>
class Ring {
 public:
  explicit Ring(std::size_t capacity = 0) : slots_(capacity) {}
  void reset_capacity(std::size_t capacity) {
    slots_.assign(capacity, T{});
    head_ = size_ = 0;
  }
  bool push_back(const T& v) noexcept {
    if (size_ == slots_.size()) return false;
    slots_[wrap(head_ + size_)] = v;
    ++size_;
    return true;
  }
  bool push_front(const T& v) noexcept {
    if (size_ == slots_.size()) return false;
    head_ = wrap(head_ + slots_.size() - 1);
    slots_[head_] = v;
    ++size_;
    return true;
  }
  void pop_front() noexcept {
    head_ = wrap(head_ + 1);
    --size_;
  }
  [[nodiscard]] T& front() noexcept { return slots_[head_]; }
  [[nodiscard]] const T& front() const noexcept { return slots_[head_]; }
  [[nodiscard]] const T& operator[](std::size_t i) const noexcept { return slots_[wrap(head_ + i)]; }
  [[nodiscard]] std::size_t size() const noexcept { return size_; }
  [[nodiscard]] bool empty() const noexcept { return size_ == 0; }
  [[nodiscard]] bool full() const noexcept { return size_ == slots_.size(); }
  [[nodiscard]] std::size_t capacity() const noexcept { return slots_.size(); }
  void clear() noexcept { head_ = size_ = 0; }

 private:
  [[nodiscard]] std::size_t wrap(std::size_t i) const noexcept { return slots_.empty() ? 0 : i % slots_.size(); }
  std::vector<T> slots_;
  std::size_t head_ = 0;
  std::size_t size_ = 0;
};

}  // namespace hapticsim::vbus
