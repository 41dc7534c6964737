#include "stm32g474/motor_pwm.hpp"

#include "stm32g474/stm32g474_regs.hpp"

namespace hapticsim::board::stm32 {
namespace {
constexpr std::uint32_t kArr = kSysClkHz / (2u * 20'000u) - 1u;  // centre-aligned: two counts per period
constexpr unsigned kDirPins[3] = {0, 1, 2};
constexpr unsigned kEnablePin = 3;
}  // namespace

void pwm_init() {
  rcc::apb2enr() = rcc::apb2enr() | rcc::kApb2Tim1;
  rcc::ahb2enr() = rcc::ahb2enr() | rcc::kAhb2GpioA | rcc::kAhb2GpioC;
  for (unsigned p : kDirPins) gpio::set_mode(gpio::kC, p, gpio::Mode::kOutput);
  gpio::clear(gpio::kC, kEnablePin);
  gpio::set_mode(gpio::kC, kEnablePin, gpio::Mode::kOutput);
  gpio::set_af(gpio::kA, 8, 6);   // TIM1_CH1
  gpio::set_af(gpio::kA, 9, 6);   // TIM1_CH2
  gpio::set_af(gpio::kA, 10, 6);  // TIM1_CH3

  const std::uintptr_t t = tim::kTim1;
  tim::psc(t) = 0;
  tim::arr(t) = kArr;
  // PWM mode 1 with preload on CH1..CH3, so a new compare takes effect at the period boundary.
  tim::ccmr1(t) = (6u << 4) | (1u << 3) | (6u << 12) | (1u << 11);
  tim::ccmr2(t) = (6u << 4) | (1u << 3);
  for (unsigned ch = 1; ch <= 3; ++ch) tim::ccr(t, ch) = 0;
  tim::ccer(t) = (1u << 0) | (1u << 4) | (1u << 8);
  tim::cr1(t) = tim::kCr1Arpe | tim::kCr1CmsCenter1;
  tim::egr(t) = tim::kEgrUg;
  tim::bdtr(t) = tim::kBdtrMoe;
  tim::cr1(t) = tim::cr1(t) | tim::kCr1Cen;
}

void pwm_set(const float duty[3]) {
  for (unsigned i = 0; i < 3; ++i) {
    float d = duty[i];
    if (!(d >= -1.0f && d <= 1.0f)) d = 0.0f;
    if (d < 0.0f) {
      gpio::set(gpio::kC, kDirPins[i]);
      d = -d;
    } else {
      gpio::clear(gpio::kC, kDirPins[i]);
    }
    tim::ccr(tim::kTim1, i + 1) = static_cast<std::uint32_t>(d * static_cast<float>(kArr));
  }
  gpio::set(gpio::kC, kEnablePin);
}

void pwm_off() {
  gpio::clear(gpio::kC, kEnablePin);
  tim::bdtr(tim::kTim1) = tim::bdtr(tim::kTim1) & ~tim::kBdtrMoe;
  for (unsigned ch = 1; ch <= 3; ++ch) tim::ccr(tim::kTim1, ch) = 0;
}

}  // namespace hapticsim::board::stm32
