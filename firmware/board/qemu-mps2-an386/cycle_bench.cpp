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
// Ticks of the force-error comparison: one period of the pressing trajectory from the first touch.
constexpr unsigned kErrTicks = 400;
core::Vec3<float> g_ref[kErrTicks];  // the converged solve's force per tick (.bss)

const char* variant_name(LoopVariant v) {
  switch (v) {
    case LoopVariant::kFullLoopS1: return "core_fullloop_50it_s1";
    case LoopVariant::kOnePassS1: return "core_onepass_50it_s1";
    case LoopVariant::kOnePass1: return "core_onepass_1it";
    case LoopVariant::kBudget4: return "core_onepass_1it_4nodes";
    case LoopVariant::kReference: return "core_reference";
  }
  return "?";
}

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
  // The core's fast loop (patch store + block 540 face tracking + method 600, sticky node) through the app.
  static CoreContactEngine core_engine;
  static fw::FirmwareApp core_app(core_engine, build);
  core_app.boot(true);
  core_app.command(fw::Command::kArm);
  constexpr LoopVariant kTimed[] = {LoopVariant::kFullLoopS1, LoopVariant::kOnePassS1, LoopVariant::kOnePass1,
                                    LoopVariant::kBudget4};
  for (const LoopVariant variant : kTimed) {
    for (int nodes : {7, 16, 32, 64}) {
      core_engine.configure(nodes, variant);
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
      const char* name = variant_name(variant);
      print_case(core_app.state() == fw::State::kInContact ? name : "core_NOT_IN_CONTACT", nodes, c, empty, milli_ipc);
      semihost::write("CORESTATS case=");
      semihost::write(name);
      semihost::write(" nodes=");
      semihost::write_u32(static_cast<std::uint32_t>(nodes));
      semihost::write(" iterations_per_tick=");
      semihost::write_fixed(core_engine.total_iterations() * 1000u / kIterations);
      semihost::write(" passes_per_tick=");
      semihost::write_fixed(core_engine.total_passes() * 1000u / kIterations);
      semihost::write("\n");
    }
  }
  // Error of each per-tick configuration against a converged solve on the same patch and trajectory
  // (untimed): the force on the hand of every tick from the first touch, RMS and max over kErrTicks.
  for (int stiff = 0; stiff < 2; ++stiff) {
    // (64 nodes left out: its converged reference costs minutes of QEMU time per run.)
    for (int nodes : {7, 16, 32}) {
      if (stiff == 1 && nodes != 32) continue;
      core_engine.configure(nodes, LoopVariant::kReference, stiff == 1);
      float peak = 0.0f;
      for (unsigned k = 0; k < kErrTicks; ++k) {
        g_ref[k] = core_engine.step(fw::ToolState{core_engine.tip(k), {0.0f, 0.0f, 1.0f}}, 1e-4f).force;
        peak = peak > core::norm(g_ref[k]) ? peak : core::norm(g_ref[k]);
      }
      for (const LoopVariant variant : kTimed) {
        core_engine.configure(nodes, variant, stiff == 1);
        float sum2 = 0.0f, worst = 0.0f;
        bool finite = true;
        for (unsigned k = 0; k < kErrTicks; ++k) {
          const core::Vec3<float> f = core_engine.step(fw::ToolState{core_engine.tip(k), {0.0f, 0.0f, 1.0f}}, 1e-4f).force;
          finite = finite && core::is_finite(f);
          const float e = core::norm(f - g_ref[k]);
          sum2 += e * e;
          worst = worst > e ? worst : e;
        }
        const float rms = __builtin_sqrtf(sum2 / static_cast<float>(kErrTicks));
        semihost::write("FORCEERR case=");
        semihost::write(variant_name(variant));
        semihost::write(stiff == 1 ? " scene=stiff" : " scene=normal");
        semihost::write(" nodes=");
        semihost::write_u32(static_cast<std::uint32_t>(nodes));
        semihost::write(" rms_uN=");
        semihost::write_u32(static_cast<std::uint32_t>(rms * 1e6f));
        semihost::write(" max_uN=");
        semihost::write_u32(static_cast<std::uint32_t>(worst * 1e6f));
        semihost::write(" ref_peak_uN=");
        semihost::write_u32(static_cast<std::uint32_t>(peak * 1e6f));
        semihost::write(finite ? " finite=1\n" : " finite=0\n");
      }
    }
  }
  systick::ctrl() = 0;
  return 0;
}

}  // namespace hapticsim::board
