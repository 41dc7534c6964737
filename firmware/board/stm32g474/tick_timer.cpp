#include "stm32g474/tick_timer.hpp"

#include "stm32g474/stm32g474_regs.hpp"

namespace hapticsim::board::stm32 {
namespace {
void (*volatile g_on_tick)() = nullptr;
}

void tick_timer_start(void (*on_tick)()) {
  g_on_tick = on_tick;
  rcc::apb1enr1() = rcc::apb1enr1() | rcc::kApb1Tim6;
  const std::uintptr_t t = tim::kTim6;
  tim::psc(t) = 0;
  tim::arr(t) = kSysClkHz / kTickHz - 1u;
  tim::egr(t) = tim::kEgrUg;
  tim::sr(t) = 0;
  tim::dier(t) = tim::kDierUie;
  nvic::ipr(irq::kTim6Dac) = 0;  // highest priority
  nvic::enable(irq::kTim6Dac);
  tim::cr1(t) = tim::kCr1Cen;
}

}  // namespace hapticsim::board::stm32

extern "C" void TIM6_DAC_IRQHandler() {
  using namespace hapticsim::board::stm32;
  tim::sr(tim::kTim6) = ~tim::kSrUif;  // rc_w0: clear only UIF
  void (*fn)() = g_on_tick;
  if (fn != nullptr) fn();
}
