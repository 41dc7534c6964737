// FDCAN1, register level, polled: CAN FD at 1 Mbit/s arbitration / 5 Mbit/s data with bit-rate switching
// (the default profile of DESIGN.md), or classic CAN at 1 Mbit/s. Transmit through the 3-element Tx FIFO,
// receive from Rx FIFO 0 (all standard-id frames accepted; the protocol layer filters). Pins PA11/PA12.
#pragma once

#include <cstdint>

namespace hapticsim::board::stm32 {

struct CanFrame {
  std::uint32_t id = 0;  // 11-bit standard identifier
  std::uint8_t len = 0;  // payload bytes (0..8 classic, up to 64 FD)
  bool fd = false;       // FD format
  bool brs = false;      // bit-rate switch in the data phase
  std::uint8_t data[64]{};
};

enum class CanProfile : std::uint8_t { kFd1M5M, kClassic1M };

class Fdcan1 {
 public:
  void init(CanProfile profile);
  // False when the Tx FIFO is full (the caller drops or retries next tick; it never blocks the loop).
  bool send(const CanFrame& f);
  // False when Rx FIFO 0 is empty.
  bool receive(CanFrame* f);
  bool bus_off() const;
  std::uint32_t error_counters() const;
};

}  // namespace hapticsim::board::stm32
