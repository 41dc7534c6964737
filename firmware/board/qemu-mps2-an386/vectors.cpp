// Vector table of the mps2-an386 image: the shared Cortex-M4 system vectors (cortex_m/vector_table.hpp) with
// SysTick driving the 10 kHz tick, and the 32 interrupts of the AN386 FPGA image, none of them used (the UARTs
// are polled): a stray one is a fault.
#include "cortex_m/vector_table.hpp"

extern "C" void SysTick_Handler();
extern "C" void hapticsim_default_handler() { HardFault_Handler(); }

namespace {
constexpr hapticsim::board::VectorTable<32> make_table() { return hapticsim::board::cortex_m4_vectors<32>(SysTick_Handler); }
}  // namespace

__attribute__((section(".isr_vector"), used)) constinit const hapticsim::board::VectorTable<32> g_vectors = make_table();
