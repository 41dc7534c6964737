#include "stm32g474/encoders.hpp"

#include "stm32g474/stm32g474_regs.hpp"

namespace hapticsim::board::stm32 {
namespace {
constexpr std::uintptr_t kTimers[3] = {tim::kTim2, tim::kTim3, tim::kTim4};
std::uint16_t g_last16[3] = {};
std::int32_t g_ext[3] = {};

void setup(std::uintptr_t t, std::uint32_t arr) {
  tim::cr1(t) = 0;
  tim::smcr(t) = tim::kSmsEncoder3;
  // CC1S = CC2S = 01 (TI1, TI2 inputs) with a digital filter of 8 samples against edge noise.
  tim::ccmr1(t) = (1u << 0) | (3u << 4) | (1u << 8) | (3u << 12);
  tim::ccer(t) = 0;
  tim::arr(t) = arr;
  tim::cnt(t) = 0;
  tim::cr1(t) = tim::kCr1Cen;
}
}  // namespace

void encoders_init() {
  rcc::apb1enr1() = rcc::apb1enr1() | rcc::kApb1Tim2 | rcc::kApb1Tim3 | rcc::kApb1Tim4;
  rcc::ahb2enr() = rcc::ahb2enr() | rcc::kAhb2GpioA | rcc::kAhb2GpioB;
  gpio::set_af(gpio::kA, 0, 1);  // TIM2_CH1
  gpio::set_af(gpio::kA, 1, 1);  // TIM2_CH2
  gpio::set_af(gpio::kA, 6, 2);  // TIM3_CH1
  gpio::set_af(gpio::kA, 7, 2);  // TIM3_CH2
  gpio::set_af(gpio::kB, 6, 2);  // TIM4_CH1
  gpio::set_af(gpio::kB, 7, 2);  // TIM4_CH2
  setup(tim::kTim2, 0xFFFFFFFFu);
  setup(tim::kTim3, 0xFFFFu);
  setup(tim::kTim4, 0xFFFFu);
}

void encoders_read(std::int32_t counts[3]) {
  counts[0] = static_cast<std::int32_t>(tim::cnt(tim::kTim2));
  for (int i = 1; i < 3; ++i) {
    const auto now = static_cast<std::uint16_t>(tim::cnt(kTimers[i]) & 0xFFFFu);
    // Wrapping 16-bit difference, sign-extended: correct while |motion| < 32768 counts per read.
    g_ext[i] += static_cast<std::int16_t>(static_cast<std::uint16_t>(now - g_last16[i]));
    g_last16[i] = now;
    counts[i] = g_ext[i];
  }
}

}  // namespace hapticsim::board::stm32
