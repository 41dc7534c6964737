#include "qemu-mps2-an386/board.hpp"

#include "cortex_m/cortex_m.hpp"
#include "cortex_m/runtime.hpp"
#include "qemu-mps2-an386/semihosting.hpp"

namespace hapticsim::board {

volatile Outputs g_outputs{};

namespace {
void (*volatile g_on_tick)() = nullptr;
volatile std::uint32_t g_ticks = 0;
}  // namespace

void outputs_off() {
  for (int i = 0; i < 3; ++i) g_outputs.duty[i] = 0.0f;
  g_outputs.off = 1;
}

void fatal(FatalCause cause, std::uint32_t pc) {
  irq_disable();
  outputs_off();
  semihost::write("FATAL cause=");
  semihost::write_u32(static_cast<std::uint32_t>(cause));
  semihost::write(" pc=");
  semihost::write_hex(pc);
  // Configurable fault status: MemManage bits 0..7 (the MPU stack guard), BusFault 8..15, UsageFault 16..31.
  semihost::write(" cfsr=");
  semihost::write_hex(scb::cfsr());
  semihost::write(g_outputs.off == 1 ? " outputs_off=1\n" : " outputs_off=0\n");
  semihost::exit(kFatalExitBase + static_cast<int>(cause));
}

void start_tick(void (*on_tick)()) {
  g_on_tick = on_tick;
  systick::ctrl() = 0;
  systick::load() = kSysClkHz / kTickHz - 1u;
  systick::val() = 0;
  systick::ctrl() = systick::kEnable | systick::kTickInt | systick::kClkSourceCpu;
}

void stop_tick() {
  systick::ctrl() = 0;
  g_on_tick = nullptr;
}

std::uint32_t tick_count() { return g_ticks; }

}  // namespace hapticsim::board

extern "C" void SysTick_Handler() {
  hapticsim::board::g_ticks = hapticsim::board::g_ticks + 1u;
  void (*fn)() = hapticsim::board::g_on_tick;
  if (fn != nullptr) fn();
}
