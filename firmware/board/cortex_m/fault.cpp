// Fault handling shared by the boards. Every fault vector lands in FaultEntry, which first moves the
// stack pointer back to the top of the stack: after a stack overflow the old SP points into the guard
// area, and any push there would fault again and lock the core up with the motors still driven. Then the
// board zeroes the outputs and stops.
#include <cstdint>

#include "cortex_m/mpu_guard.hpp"
#include "cortex_m/runtime.hpp"

extern "C" {
extern std::uint32_t _stack_limit[], _estack[];

[[noreturn]] void hapticsim_fault_c(const std::uint32_t* frame) {
  // The stacked PC is word 6 of the exception frame, if the frame lies in the usable stack (a frame in the
  // MPU guard region was never written: stacking itself faulted).
  std::uint32_t pc = 0;
  const auto lo = reinterpret_cast<std::uintptr_t>(_stack_limit) + hapticsim::board::kMpuGuardBytes;
  const auto hi = reinterpret_cast<std::uintptr_t>(_estack);
  const auto f = reinterpret_cast<std::uintptr_t>(frame);
  if (f >= lo && f + 32u <= hi) pc = frame[6];
  hapticsim::board::fatal(hapticsim::board::FatalCause::kHardFault, pc);
}

__attribute__((naked)) void HardFault_Handler() {
  __asm volatile(
      "tst lr, #4        \n"  // which stack held the frame
      "ite eq            \n"
      "mrseq r0, msp     \n"
      "mrsne r0, psp     \n"
      "ldr r1, =_estack  \n"
      "mov sp, r1        \n"
      "b hapticsim_fault_c \n"
      ".ltorg            \n");
}
}
