// The QEMU stand-in board: SysTick at 10 kHz, UART0, and actuator outputs that are plain memory (there is
// no PWM in the model; the self test and SIL read the commanded duty from here).
#pragma once

#include <cstdint>

namespace hapticsim::board {

inline constexpr std::uint32_t kSysClkHz = 25'000'000;  // MPS2 FPGA system clock as QEMU models it
inline constexpr std::uint32_t kTickHz = 10'000;

struct Outputs {
  float duty[3];
  std::uint32_t off;  // 1 after outputs_off()
};
extern volatile Outputs g_outputs;

// SysTick at kTickHz with its interrupt; `on_tick` runs in the interrupt.
void start_tick(void (*on_tick)());
void stop_tick();
std::uint32_t tick_count();

}  // namespace hapticsim::board
