#include "cortex_m/cortex_m.hpp"
#include "cortex_m/runtime.hpp"
#include "stm32g474/motor_pwm.hpp"

namespace hapticsim::board {

// Kept in .bss for a debugger to read after a fault (cause and faulting PC).
volatile std::uint32_t g_fatal_cause = 0;
volatile std::uint32_t g_fatal_pc = 0;

void outputs_off() { stm32::pwm_off(); }

void fatal(FatalCause cause, std::uint32_t pc) {
  irq_disable();
  outputs_off();
  g_fatal_cause = static_cast<std::uint32_t>(cause);
  g_fatal_pc = pc;
  // Stay here with the drivers off; the host sees the heartbeat stop and the user feels no force.
  for (;;) {
    outputs_off();
  }
}

}  // namespace hapticsim::board
