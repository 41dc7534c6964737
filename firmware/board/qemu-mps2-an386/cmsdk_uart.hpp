// ARM CMSDK APB UART (UART0 of the MPS2 FPGA images; QEMU's cmsdk-apb-uart). Polled, byte at a time.
// QEMU connects UART0 to the host side (a TCP socket served by the virtual bus, or a file in the tests) and
// UART1 to the bench's sensor link (the second -serial option).
#pragma once

#include <cstdint>

namespace hapticsim::board {

class CmsdkUart {
 public:
  explicit CmsdkUart(std::uintptr_t base) : base_(base) {}

  // Enables TX and RX at `baud` from the peripheral clock. QEMU checks BAUDDIV >= 16 before it sends.
  void init(std::uint32_t pclk_hz, std::uint32_t baud);
  // Blocks while the TX holding register is full.
  void put(std::uint8_t byte);
  void write(const char* s);
  // Non-blocking: true and *byte when a byte was waiting.
  bool get(std::uint8_t* byte);

 private:
  volatile std::uint32_t& r(std::uint32_t off) const { return *reinterpret_cast<volatile std::uint32_t*>(base_ + off); }
  std::uintptr_t base_;
};

inline constexpr std::uintptr_t kUart0Base = 0x40004000u;  // CAN frames (virtual bus)
inline constexpr std::uintptr_t kUart1Base = 0x40005000u;  // tool-pose samples (SENSOR_LINK.md)

}  // namespace hapticsim::board
