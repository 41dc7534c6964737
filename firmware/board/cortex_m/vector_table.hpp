// The Cortex-M4 vector table shared by the boards: the 16 system entries are the same on every image (initial
// stack pointer, Reset_Handler, every fault to the shared fault entry that zeroes the outputs, the unused
// system calls and every interrupt to the default handler, which treats a stray one as a fault); a board
// builds its table with cortex_m4_vectors<IrqCount>(systick) and then sets only the interrupts it uses.
// Everything is constexpr, so the table is constant-initialised into .isr_vector (flash) and
// firmware/tools/check_image.py checks it in the ELF.
#pragma once

#include <cstddef>
#include <cstdint>

extern "C" {
extern std::uint32_t _estack[];
void Reset_Handler();
void HardFault_Handler();
void hapticsim_default_handler();
}

namespace hapticsim::board {

union Vector {
  void (*handler)();
  const void* stack_top;
};

inline constexpr std::size_t kSystemVectorCount = 16;

template <std::size_t IrqCount>
struct VectorTable {
  Vector entry[kSystemVectorCount + IrqCount];
  // Entry of external interrupt `irq` (the device's IRQ number).
  constexpr void set_irq(std::size_t irq, void (*handler)()) { entry[kSystemVectorCount + irq].handler = handler; }
};

// `systick`: the board's SysTick handler, or hapticsim_default_handler when another timer drives the tick.
template <std::size_t IrqCount>
constexpr VectorTable<IrqCount> cortex_m4_vectors(void (*systick)()) {
  VectorTable<IrqCount> t{};
  t.entry[0].stack_top = _estack;
  t.entry[1].handler = Reset_Handler;
  t.entry[2].handler = HardFault_Handler;  // NMI
  t.entry[3].handler = HardFault_Handler;  // HardFault
  t.entry[4].handler = HardFault_Handler;  // MemManage (the MPU stack guard)
  t.entry[5].handler = HardFault_Handler;  // BusFault
  t.entry[6].handler = HardFault_Handler;  // UsageFault
  // 7..10 and 13 are reserved: left zero.
  t.entry[11].handler = hapticsim_default_handler;  // SVCall
  t.entry[12].handler = hapticsim_default_handler;  // DebugMonitor
  t.entry[14].handler = hapticsim_default_handler;  // PendSV
  t.entry[15].handler = systick;
  for (std::size_t i = kSystemVectorCount; i < kSystemVectorCount + IrqCount; ++i) {
    t.entry[i].handler = hapticsim_default_handler;
  }
  return t;
}

}  // namespace hapticsim::board
