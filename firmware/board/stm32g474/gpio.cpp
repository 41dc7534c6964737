#include "stm32g474/stm32g474_regs.hpp"

namespace hapticsim::board::stm32::gpio {

void set_mode(std::uintptr_t port, unsigned pin, Mode m) {
  const unsigned s = 2u * pin;
  moder(port) = (moder(port) & ~(3u << s)) | (static_cast<std::uint32_t>(m) << s);
}

void set_af(std::uintptr_t port, unsigned pin, unsigned af) {
  const unsigned s = 4u * (pin % 8u);
  afr(port, pin) = (afr(port, pin) & ~(0xFu << s)) | (af << s);
  ospeedr(port) = ospeedr(port) | (3u << (2u * pin));
  set_mode(port, pin, Mode::kAlternate);
}

}  // namespace hapticsim::board::stm32::gpio
