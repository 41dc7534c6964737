// The 10 kHz fast-loop tick from TIM6 (basic timer, 170 MHz, no prescaler, ARR 16999), at the highest
// interrupt priority so bus traffic in the main loop never delays the force update.
#pragma once

namespace hapticsim::board::stm32 {

void tick_timer_start(void (*on_tick)());

}  // namespace hapticsim::board::stm32
