// Vector table of the STM32G474 image: the shared Cortex-M4 system vectors (cortex_m/vector_table.hpp) and the
// device's 102 interrupts (RM0440 table 97). TIM6 drives the tick (SysTick is unused); interrupts that are not
// used go to the default handler, which treats a stray interrupt as a fault.
// firmware/tools/check_image.py checks the table in the ELF: initial SP inside RAM, every vector a Thumb
// address inside flash.
#include "cortex_m/vector_table.hpp"

extern "C" {
void TIM6_DAC_IRQHandler();
void FDCAN1_IT0_IRQHandler();
void FDCAN1_IT1_IRQHandler();
}

extern "C" void hapticsim_default_handler() { HardFault_Handler(); }
// The FDCAN is polled; its interrupt lines are routed here only so an accidental enable is harmless.
extern "C" void FDCAN1_IT0_IRQHandler() {}
extern "C" void FDCAN1_IT1_IRQHandler() {}

namespace {
constexpr std::size_t kIrqFdcan1It0 = 21;
constexpr std::size_t kIrqFdcan1It1 = 22;
constexpr std::size_t kIrqTim6Dac = 54;

constexpr hapticsim::board::VectorTable<102> make_table() {
  auto t = hapticsim::board::cortex_m4_vectors<102>(hapticsim_default_handler);
  t.set_irq(kIrqFdcan1It0, FDCAN1_IT0_IRQHandler);
  t.set_irq(kIrqFdcan1It1, FDCAN1_IT1_IRQHandler);
  t.set_irq(kIrqTim6Dac, TIM6_DAC_IRQHandler);
  return t;
}
}  // namespace

__attribute__((section(".isr_vector"), used)) constinit const hapticsim::board::VectorTable<102> g_vectors = make_table();
