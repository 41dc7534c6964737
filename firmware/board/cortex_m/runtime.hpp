// The contract between the shared Cortex-M start-up / fault code and each board.
#pragma once

#include <cstdint>

#include "cortex_m/mpu_guard.hpp"

namespace hapticsim::board {

// Why the firmware stopped. Codes are also the QEMU image's exit status minus kFatalExitBase.
enum class FatalCause : std::uint32_t {
  kHardFault = 1,    // HardFault / MemManage / BusFault / UsageFault / NMI
  kHeap = 2,         // malloc, new or _sbrk after start-up: forbidden by the firmware rules
  kStackGuard = 3,   // the stack canary was overwritten
  kAbort = 4,        // abort(), a pure virtual call, a failed assertion
};
inline constexpr int kFatalExitBase = 100;

// Implemented by each board: put every actuator output into its safe state (zero force) at once. Must
// work from any context, including a fault handler with a freshly reset stack; touches registers only.
void outputs_off();

// Implemented by each board: outputs off, report where possible, then stop (QEMU: exit; board: stay off).
[[noreturn]] void fatal(FatalCause cause, std::uint32_t pc);

// The stack region from the linker script (grows down from the top; the bottom words are the canary).
std::uint32_t* stack_bottom();
std::uint32_t* stack_top();
inline std::uint32_t stack_words() { return static_cast<std::uint32_t>(stack_top() - stack_bottom()); }
// The painted part above the MPU guard region (cortex_m/mpu_guard.hpp): where the canary and the high-water
// mark are read (the guard itself is not readable once the MPU is on).
inline const std::uint32_t* stack_canary_bottom() { return stack_bottom() + kMpuGuardWords; }
inline std::uint32_t stack_canary_words() { return stack_words() - kMpuGuardWords; }

}  // namespace hapticsim::board

// The board's entry point, called by Reset_Handler (C++ forbids calling main() itself).
namespace hapticsim::board {
int board_main();
}
