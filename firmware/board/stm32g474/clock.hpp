#pragma once

namespace hapticsim::board::stm32 {

// 170 MHz SYSCLK from HSI16 through the PLL (M=4, N=85, R=2), range-1 boost, 4 flash wait states,
// APB1 = APB2 = 170 MHz, FDCAN kernel clock = PCLK1.
void clock_init();

}  // namespace hapticsim::board::stm32
