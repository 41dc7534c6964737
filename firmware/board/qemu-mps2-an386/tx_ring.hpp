// Byte ring from the frame producers (the tick interrupt's status streams, the main loop's replies) to the
// UART, drained by the main loop. Whole frames only: a frame that does not fit is dropped and counted (the
// UART stands in for a CAN controller whose Tx FIFO is full), never half-written, so the other side's COBS
// decoder never sees a torn packet. Single consumer (main loop); producers are the interrupt and the main loop
// with the interrupt masked, so at most one producer runs at a time.
#pragma once

#include <cstddef>
#include <cstdint>

namespace hapticsim::board {

template <std::size_t N>
class TxRing {
  static_assert((N & (N - 1)) == 0, "power of two");

 public:
  bool push(const std::uint8_t* bytes, std::size_t n) {
    const std::uint32_t head = head_, tail = tail_;
    if (N - (head - tail) < n) {
      dropped_ = dropped_ + 1u;
      return false;
    }
    for (std::size_t i = 0; i < n; ++i) buf_[(head + i) & (N - 1)] = bytes[i];
    __asm volatile("" ::: "memory");  // bytes before the index that publishes them
    head_ = head + static_cast<std::uint32_t>(n);
    return true;
  }
  bool pop(std::uint8_t* byte) {
    const std::uint32_t tail = tail_;
    if (tail == head_) return false;
    *byte = buf_[tail & (N - 1)];
    tail_ = tail + 1u;
    return true;
  }
  bool empty() const { return head_ == tail_; }
  std::uint32_t dropped() const { return dropped_; }

 private:
  std::uint8_t buf_[N]{};
  volatile std::uint32_t head_ = 0;
  volatile std::uint32_t tail_ = 0;
  volatile std::uint32_t dropped_ = 0;
};

}  // namespace hapticsim::board
