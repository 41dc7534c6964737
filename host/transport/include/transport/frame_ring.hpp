// Fixed-capacity FIFO of frames: the receive queue of every transport. One allocation at construction.
#pragma once

#include <cstddef>
#include <vector>

#include "transport/can_frame.hpp"

namespace hapticsim::transport {

class FrameRing {
 public:
  explicit FrameRing(std::size_t capacity) : slots_(capacity == 0 ? 1 : capacity) {}
  // False (and the frame is not stored) when full.
  bool push(const CanFrame& f) noexcept {
    if (size_ == slots_.size()) return false;
    slots_[(head_ + size_) % slots_.size()] = f;
    ++size_;
    return true;
  }
  bool pop(CanFrame& out) noexcept {
    if (size_ == 0) return false;
    out = slots_[head_];
    head_ = (head_ + 1) % slots_.size();
    --size_;
    return true;
  }
  // The i-th oldest frame (i < size()).
  [[nodiscard]] const CanFrame& at(std::size_t i) const noexcept { return slots_[(head_ + i) % slots_.size()]; }
  // Removes the i-th oldest frame (i < size()), keeping the order of the others.
  void erase(std::size_t i) noexcept {
    for (std::size_t k = i; k + 1 < size_; ++k) slots_[(head_ + k) % slots_.size()] = slots_[(head_ + k + 1) % slots_.size()];
    --size_;
  }
  [[nodiscard]] std::size_t size() const noexcept { return size_; }
  [[nodiscard]] bool empty() const noexcept { return size_ == 0; }
  void clear() noexcept { head_ = size_ = 0; }

 private:
  std::vector<CanFrame> slots_;
  std::size_t head_ = 0;
  std::size_t size_ = 0;
};

}  // namespace hapticsim::transport
