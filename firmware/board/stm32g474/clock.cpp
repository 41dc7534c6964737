#include "stm32g474/clock.hpp"

#include "stm32g474/stm32g474_regs.hpp"

namespace hapticsim::board::stm32 {

void clock_init() {
  rcc::apb1enr1() = rcc::apb1enr1() | rcc::kApb1Pwr;
  rcc::cr() = rcc::cr() | rcc::kCrHsiOn;
  while ((rcc::cr() & rcc::kCrHsiRdy) == 0) {
  }
  // Boost mode first (RM0440 6.1.5): above 150 MHz the core regulator must be in range-1 boost.
  pwr::cr5() = pwr::cr5() & ~pwr::kCr5R1Mode;
  flash::acr() = flash::kLatency4Ws | flash::kPrften | flash::kIcen | flash::kDcen;
  while ((flash::acr() & 0xFu) != flash::kLatency4Ws) {
  }
  // PLL: HSI16 / M(4) = 4 MHz, * N(85) = 340 MHz VCO, / R(2) = 170 MHz.
  rcc::pllcfgr() = (2u << 0)      // PLLSRC = HSI16
                   | (3u << 4)    // PLLM = /4
                   | (85u << 8)   // PLLN = x85
                   | (1u << 24)   // PLLREN
                   | (0u << 25);  // PLLR = /2
  rcc::cr() = rcc::cr() | rcc::kCrPllOn;
  while ((rcc::cr() & rcc::kCrPllRdy) == 0) {
  }
  // Switch through AHB /2 for at least 1 us (the RM's rule for steps above 80 MHz), then /1.
  rcc::cfgr() = (rcc::cfgr() & ~0xF3u) | (0x8u << 4) | 3u;
  while (((rcc::cfgr() >> 2) & 3u) != 3u) {
  }
  for (int i = 0; i < 200; ++i) __asm volatile("nop");
  rcc::cfgr() = rcc::cfgr() & ~(0xFu << 4);
  // FDCAN kernel clock = PCLK1 (FDCANSEL = 10).
  rcc::ccipr() = (rcc::ccipr() & ~(3u << 24)) | (2u << 24);
}

}  // namespace hapticsim::board::stm32
