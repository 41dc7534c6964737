// PWM outputs for the 3 axes: TIM1 CH1..CH3 (PA8, PA9, PA10), centre-aligned 20 kHz (above hearing),
// with a direction pin per axis (PC0..PC2) and a driver enable (PC3). Sign-magnitude drive.
#pragma once

namespace hapticsim::board::stm32 {

void pwm_init();
// duty in [-1, 1] per axis; anything else (or NaN) is treated as 0. Enables the driver.
void pwm_set(const float duty[3]);
// Safe state from any context (fault handlers included): compares to 0, TIM1 main output off, driver off.
void pwm_off();

}  // namespace hapticsim::board::stm32
