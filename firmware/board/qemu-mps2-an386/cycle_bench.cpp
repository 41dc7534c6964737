#include "qemu-mps2-an386/cycle_bench.hpp"

#include <cstdint>
#include <initializer_list>

#include "app/firmware_app.hpp"
#include "cortex_m/cortex_m.hpp"
#include "qemu-mps2-an386/semihosting.hpp"
#include "qemu-mps2-an386/core_engine.hpp"
#include "qemu-mps2-an386/spring_sweep_engine.hpp"

namespace hapticsim::board {
namespace {

constexpr int kIterations = 2000;

std::uint32_t now() { return systick::val(); }
// SysTick counts down, 24 bits.
std::uint32_t elapsed(std::uint32_t start, std::uint32_t end) { return (start - end) & systick::kMaxReload; }

// 2000 iterations of exactly 10 instructions (8 nop + subs + bne): 20000 instructions.
__attribute__((noinline)) void known_loop() {
  __asm volatile(
      "movs r0, #0     \n"
      "movw r0, #2000  \n"
      "1:              \n"
      "nop \n nop \n nop \n nop \n nop \n nop \n nop \n nop \n"
      "subs r0, r0, #1 \n"
      "bne 1b          \n"
      :
      :
      : "r0", "cc");
}
constexpr std::uint64_t kKnownLoopInstructions = 2000u * 10u + 2u;

// Counts for `reps` runs of fn (batches short enough that the 24-bit counter cannot wrap twice).
template <typename Fn>
std::uint64_t measure(Fn&& fn, int reps) {
  std::uint64_t total = 0;
  for (int i = 0; i < reps; ++i) {
    const std::uint32_t t0 = now();
    fn();
    total += elapsed(t0, now());
  }
  return total;
}

void print_case(const char* name, int nodes, std::uint64_t counts, std::uint64_t empty_counts,
                std::uint64_t milli_instr_per_count) {
  const std::uint64_t net = counts > empty_counts ? counts - empty_counts : 0;
  const std::uint64_t milli_instr_per_tick = net * milli_instr_per_count / kIterations;
  semihost::write("CYCLES case=");
  semihost::write(name);
  semihost::write(" nodes=");
  semihost::write_u32(static_cast<std::uint32_t>(nodes));
  semihost::write(" instr_per_tick=");
  semihost::write_fixed(milli_instr_per_tick);
  semihost::write("\n");
}

}  // namespace

int run_cycle_bench() {
  systick::ctrl() = 0;
  systick::load() = systick::kMaxReload;
  systick::val() = 0;
  systick::ctrl() = systick::kEnable | systick::kClkSourceCpu;

  // Calibration: instructions per SysTick count (x1000), from a loop of known length.
  const std::uint64_t cal_counts = measure([] { known_loop(); }, 50);
  const std::uint64_t milli_ipc = kKnownLoopInstructions * 50u * 1000u / (cal_counts == 0 ? 1u : cal_counts);
  semihost::write("CAL instr_per_count=");
  semihost::write_fixed(milli_ipc);
  semihost::write("\n");

  const std::uint64_t empty = measure([] { __asm volatile("" ::: "memory"); }, kIterations);

  const fw::BuildInfo build{0, 0, 10000};
  static fw::NullContactEngine null_engine;
  static fw::FirmwareApp idle_app(null_engine, build);
  idle_app.boot(true);
  idle_app.command(fw::Command::kArm);
  const fw::ToolState tool{{0.001f, 0.0f, -0.002f}, {0.0f, 0.0f, 1.0f}};
  const std::uint64_t base = measure(
      [&] {
        idle_app.on_host_traffic();
        (void)idle_app.tick(tool);
      },
      kIterations);
  print_case("safety_layer_only", 0, base, empty, milli_ipc);

  static SpringSweepEngine sweep;
  static fw::FirmwareApp app(sweep, build);
  app.boot(true);
  app.command(fw::Command::kArm);
  for (int nodes : {7, 16, 32, 64}) {
    sweep.configure(nodes);
    const std::uint64_t c = measure(
        [&] {
          app.on_host_traffic();
          (void)app.tick(tool);
        },
        kIterations);
    print_case("standin_spring_sweep", nodes, c, empty, milli_ipc);
  }
  // The core's method 600 (sticky node) with face tracking, the tool pressing into the patch.
  static CoreContactEngine core_engine;
  static fw::FirmwareApp core_app(core_engine, build);
  core_app.boot(true);
  core_app.command(fw::Command::kArm);
  for (int variant = 0; variant < 2; ++variant) {
  for (int nodes : {7, 16, 32, 64}) {
    core_engine.configure(nodes, variant == 1);
    unsigned k = 0;
    // Settle into contact first so the measurement is the steady pressing, not the first touch.
    for (int i = 0; i < 400; ++i) {
      core_app.on_host_traffic();
      (void)core_app.tick(fw::ToolState{core_engine.tip(k++), {0.0f, 0.0f, 1.0f}});
    }
    core_engine.reset_totals();
    const std::uint64_t c = measure(
        [&] {
          core_app.on_host_traffic();
          (void)core_app.tick(fw::ToolState{core_engine.tip(k++), {0.0f, 0.0f, 1.0f}});
        },
        kIterations);
    const char* name = variant == 0 ? "core_method600_sticky_fullloop" : "core_method600_sticky_onepass";
    print_case(core_app.state() == fw::State::kInContact ? name : "core_NOT_IN_CONTACT", nodes, c, empty, milli_ipc);
    semihost::write("CORESTATS nodes=");
    semihost::write_u32(static_cast<std::uint32_t>(nodes));
    semihost::write(variant == 0 ? " variant=fullloop" : " variant=onepass");
    semihost::write(" iterations_per_tick=");
    semihost::write_fixed(core_engine.total_iterations() * 1000u / kIterations);
    semihost::write(" passes_per_tick=");
    semihost::write_fixed(core_engine.total_passes() * 1000u / kIterations);
    semihost::write("\n");
  }
  }
  systick::ctrl() = 0;
  return 0;
}

}  // namespace hapticsim::board
