// Vector table of the mps2-an386 image: the 16 Cortex-M4 system vectors and the 32 interrupts of the
// AN386 FPGA image. Every fault vector goes to the shared fault entry (outputs off, then stop).
#include <cstdint>

extern "C" {
extern std::uint32_t _estack[];
void Reset_Handler();
void HardFault_Handler();
void SysTick_Handler();
void hapticsim_default_handler();
}

namespace {
union Vector {
  void (*handler)();
  const void* stack_top;
};
}  // namespace

extern "C" void hapticsim_default_handler() { HardFault_Handler(); }

__attribute__((section(".isr_vector"), used)) const Vector g_vectors[16 + 32] = {
    {.stack_top = _estack},
    {.handler = Reset_Handler},
    {.handler = HardFault_Handler},  // NMI
    {.handler = HardFault_Handler},  // HardFault
    {.handler = HardFault_Handler},  // MemManage
    {.handler = HardFault_Handler},  // BusFault
    {.handler = HardFault_Handler},  // UsageFault
    {.handler = nullptr},
    {.handler = nullptr},
    {.handler = nullptr},
    {.handler = nullptr},
    {.handler = hapticsim_default_handler},  // SVCall
    {.handler = hapticsim_default_handler},  // DebugMonitor
    {.handler = nullptr},
    {.handler = hapticsim_default_handler},  // PendSV
    {.handler = SysTick_Handler},
    // External interrupts 0..31: none enabled; a stray one is a fault.
    {.handler = hapticsim_default_handler}, {.handler = hapticsim_default_handler},
    {.handler = hapticsim_default_handler}, {.handler = hapticsim_default_handler},
    {.handler = hapticsim_default_handler}, {.handler = hapticsim_default_handler},
    {.handler = hapticsim_default_handler}, {.handler = hapticsim_default_handler},
    {.handler = hapticsim_default_handler}, {.handler = hapticsim_default_handler},
    {.handler = hapticsim_default_handler}, {.handler = hapticsim_default_handler},
    {.handler = hapticsim_default_handler}, {.handler = hapticsim_default_handler},
    {.handler = hapticsim_default_handler}, {.handler = hapticsim_default_handler},
    {.handler = hapticsim_default_handler}, {.handler = hapticsim_default_handler},
    {.handler = hapticsim_default_handler}, {.handler = hapticsim_default_handler},
    {.handler = hapticsim_default_handler}, {.handler = hapticsim_default_handler},
    {.handler = hapticsim_default_handler}, {.handler = hapticsim_default_handler},
    {.handler = hapticsim_default_handler}, {.handler = hapticsim_default_handler},
    {.handler = hapticsim_default_handler}, {.handler = hapticsim_default_handler},
    {.handler = hapticsim_default_handler}, {.handler = hapticsim_default_handler},
    {.handler = hapticsim_default_handler}, {.handler = hapticsim_default_handler},
};
