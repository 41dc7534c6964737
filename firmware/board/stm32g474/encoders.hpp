// Quadrature encoder inputs for the 3 axes in the timers' encoder mode (x4 decoding in hardware):
// TIM2 (32-bit; PA0/PA1), TIM3 (16-bit; PA6/PA7), TIM4 (16-bit; PB6/PB7). The 16-bit counters are
// extended to 32 bits in software; read() must run at least once per 32768 counts of motion (it runs
// every tick, 100 us).
#pragma once

#include <cstdint>

namespace hapticsim::board::stm32 {

void encoders_init();
// Signed 32-bit position in counts per axis since start-up.
void encoders_read(std::int32_t counts[3]);

}  // namespace hapticsim::board::stm32
