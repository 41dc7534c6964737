#include "bench/cycle_bench.hpp"

#include <cstdint>
#include <initializer_list>

#include "app/firmware_app.hpp"
#include "bench/core_engine.hpp"
#include "bench/spring_sweep_engine.hpp"
#include "cortex_m/cortex_m.hpp"
#include "qemu-mps2-an386/semihosting.hpp"

namespace hapticsim::bench {
namespace {

namespace semihost = board::semihost;
namespace systick = board::systick;

constexpr int kIterations = 2000;
// Ticks of the force-error comparison: one period of the pressing trajectory from the first touch.
constexpr unsigned kErrTicks = 400;
core::Vec3<float> g_ref[kErrTicks];  // the converged solve's force per tick (.bss)

const char* variant_name(LoopVariant v) {
  switch (v) {
    case LoopVariant::kFullLoop50: return "core_fullloop_50it";
    case LoopVariant::kOnePass50: return "core_onepass_50it";
    case LoopVariant::kOnePass1: return "core_onepass_1it";
    case LoopVariant::kBudget4: return "core_onepass_1it_4nodes";
    case LoopVariant::kReference: return "core_reference";
    case LoopVariant::kBudget4Lean: return "core_onepass_1it_4nodes_lean";
    case LoopVariant::kBudget3Lean: return "core_onepass_1it_3nodes_lean";
    case LoopVariant::kBudget2Lean: return "core_onepass_1it_2nodes_lean";
    case LoopVariant::kBudget2Inner: return "core_innerfirst_1it_2nodes_lean";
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

// Phase measurement (untimed by default: nothing in the tick is instrumented; the bench calls the core's
// sub-steps itself). Each tick of the trajectory: the patch positions and a copy of the contact state are
// saved, each phase runs on them from the same start (restored before every phase, outside the timed
// window), then the real tick advances the patch untimed. So every phase sees the inputs the running tick
// sees, and the sum of the phases can be compared with the whole tick measured in the same run.
enum Phase : unsigned {
  kPhaseTrack = 0,     // block 540: track_contact on home positions (the tick's reach)
  kPhaseSelect,        // validate(prm) + block 610 select_sticky + the held-set compare
  kPhaseLevels,        // compute_levels + compute_order (only runs when the held set changes)
  kPhaseHeld,          // blocks 620-635: move_held_node of the sticky node
  kPhaseNodes,         // block 640: the tick's budgeted node updates (propagate_bounded)
  kPhaseForce,         // blocks 650/655: contact_force on the held node
  kPhaseNetForce,      // of which: the net spring force on the held node alone (static_net_force)
  kPhaseOneStep,       // one relax_step of the first node in block 640's order (the per-node kernel alone)
  kPhaseMethod600,     // method600 as a whole (610..655)
  kPhaseBoardTick,     // BoardTick: take_pending + tick as a whole (swap check, 540, events, 600)
  kPhaseCount
};
const char* phase_name(unsigned ph) {
  switch (ph) {
    case kPhaseTrack: return "face_tracking";
    case kPhaseSelect: return "validate_select";
    case kPhaseLevels: return "levels_order";
    case kPhaseHeld: return "held_node";
    case kPhaseNodes: return "node_updates";
    case kPhaseForce: return "haptic_force";
    case kPhaseNetForce: return "held_net_force";
    case kPhaseOneStep: return "one_node_step";
    case kPhaseMethod600: return "method600_total";
    case kPhaseBoardTick: return "board_tick";
  }
  return "?";
}

void print_case(const char* name, int nodes, std::uint64_t counts, std::uint64_t empty_counts,
                std::uint64_t milli_instr_per_count, const char* tag = "CYCLES") {
  const std::uint64_t net = counts > empty_counts ? counts - empty_counts : 0;
  const std::uint64_t milli_instr_per_tick = net * milli_instr_per_count / kIterations;
  semihost::write(tag);
  semihost::write(" case=");
  semihost::write(name);
  semihost::write(" nodes=");
  semihost::write_u32(static_cast<std::uint32_t>(nodes));
  semihost::write(" instr_per_tick=");
  semihost::write_fixed(milli_instr_per_tick);
  semihost::write("\n");
}

using BenchP = CoreContactEngine::P;
using BenchState = core::ContactState<float, BenchP::kMaxNodes>;

// What every phase function gets: the running patch, a copy of the contact state, this tick's inputs.
struct PhaseCtx {
  BenchP* p = nullptr;
  BenchState* st = nullptr;
  CoreContactEngine::Store* store = nullptr;
  CoreContactEngine::Tick* tick = nullptr;
  core::HomeFaceCache<float>* cache = nullptr;
  core::TechniqueParams<float> prm{};
  float reach = 0.0f;
  core::ContactInput<float> in{};
  core::Vec3<float> tp{};
  int face = -1;
  std::uint64_t nodes_moved = 0;
};

// One function per phase, none inlined into another: each has its own small frame (the MPU guard is 1 KiB) and
// the timed call costs the same few instructions for all of them.
[[gnu::noinline]] int ph_track(PhaseCtx& c) {
  return core::track_contact(*c.p, c.face, c.tp, core::Vec3<float>{0.0f, 0.0f, 1.0f}, false, c.reach,
                             c.prm.relax.lean ? c.cache : nullptr).face;
}
[[gnu::noinline]] int ph_select(PhaseCtx& c) {
  const int(&fn)[3] = c.p->face_node[c.in.face];
  int want = -1;
  if (core::validate(c.prm).ok()) want = core::detail::select_sticky(*c.p, fn, c.in.bary, c.st->held[0], c.prm.select_hysteresis);
  return want != c.st->held[0];
}
[[gnu::noinline]] int ph_levels(PhaseCtx& c) {
  static signed char level[BenchP::kMaxNodes];
  static int order[BenchP::kMaxNodes];
  static int level_end[BenchP::kMaxNodes + 1];
  int top = 0;
  core::compute_levels(*c.p, c.st->held_mask, level);
  return core::compute_order(*c.p, c.st->held_mask, level, order, level_end, &top);
}
[[gnu::noinline]] int ph_held(PhaseCtx& c) { return core::detail::move_held_node(*c.p, c.st->held[0], c.tp, c.prm) > 0.0f; }
[[gnu::noinline]] int ph_nodes(PhaseCtx& c) {
  BenchState& st = *c.st;
  int budget = c.prm.node_budget > 0 ? c.prm.node_budget : -1;
  if (!st.pass_open && st.frontier < st.max_level) ++st.frontier;
  float move = 0.0f;
  const int start = st.pass_open ? st.cursor : 0;
  const bool done = core::detail::propagate_bounded(*c.p, st, st.level_end[st.frontier], &budget, c.prm.relax, &move);
  c.nodes_moved += static_cast<unsigned>((st.pass_open ? st.cursor : st.pass_limit) - start);
  return done;
}
[[gnu::noinline]] int ph_one_step(PhaseCtx& c) {
  return c.st->order_count > 0 && core::is_finite(core::relax_step(*c.p, c.st->order[0], c.prm.relax));
}
[[gnu::noinline]] int ph_force(PhaseCtx& c) {
  core::ContactOutput<float> out;
  core::contact_force<kBoardFeatures>(*c.p, *c.st, c.in, c.prm, out,
                                      c.st->normal_face == c.in.face ? &c.st->unit_normal : nullptr);
  return out.normal > 0.0f;
}
[[gnu::noinline]] int ph_net_force(PhaseCtx& c) {
  return core::static_net_force(*c.p, c.st->held[0], c.p->pos[c.st->held[0]]).z > 0.0f;
}
[[gnu::noinline]] int ph_method600(PhaseCtx& c) { return core::method600<kBoardFeatures>(*c.p, *c.st, c.in, c.prm).iterations; }
[[gnu::noinline]] int ph_board_tick(PhaseCtx& c) {
  (void)c.tick->take_pending(*c.store);
  c.tick->input().tool_point = c.tp;
  return c.tick->tick(*c.p, core::Vec3<float>{0.0f, 0.0f, 1.0f}).iterations;
}

int run_phase(unsigned ph, PhaseCtx& c) {
  switch (ph) {
    case kPhaseTrack: return ph_track(c);
    case kPhaseSelect: return ph_select(c);
    case kPhaseLevels: return ph_levels(c);
    case kPhaseHeld: return ph_held(c);
    case kPhaseNodes: return ph_nodes(c);
    case kPhaseOneStep: return ph_one_step(c);
    case kPhaseForce: return ph_force(c);
    case kPhaseNetForce: return ph_net_force(c);
    case kPhaseMethod600: return ph_method600(c);
    case kPhaseBoardTick: return ph_board_tick(c);
  }
  return 0;
}

// The phase table rows of one configuration and patch size (see the Phase comment).
[[gnu::noinline]] void run_phases(CoreContactEngine& core_engine, LoopVariant pv, int nodes, std::uint64_t empty,
                                  std::uint64_t milli_ipc) {
  core_engine.configure(nodes, pv);
  unsigned k = 0;
  for (int i = 0; i < 400; ++i) (void)core_engine.step(fw::ToolState{core_engine.tip(k++), {0.0f, 0.0f, 1.0f}}, 1e-4f);
  std::uint64_t phase_counts[kPhaseCount] = {};
  static core::Vec3<float> saved_pos[BenchP::kMaxNodes];
  static BenchState st;
  static CoreContactEngine::Tick tick_copy;
  static core::HomeFaceCache<float> home_cache;
  static PhaseCtx c;
  home_cache.reset();
  c = PhaseCtx{};
  CoreContactEngine::Store& store = core_engine.store();
  BenchP& p = store.active();
  c.p = &p;
  c.st = &st;
  c.store = &store;
  c.tick = &tick_copy;
  c.cache = &home_cache;
  for (int t = 0; t < kIterations; ++t) {
    c.tp = core_engine.tip(k);
    c.face = core_engine.tick().face();
    for (int i = 0; i < p.node_count; ++i) saved_pos[i] = p.pos[i];
    c.prm = core_engine.tick().params();
    c.prm.dt = 1e-4f;
    c.reach = core_engine.tick().reach();
    const core::ContactTrack<float> tr =
        core::track_contact(p, c.face, c.tp, core::Vec3<float>{0.0f, 0.0f, 1.0f}, false, c.reach);
    c.in = core::ContactInput<float>{};
    c.in.face = tr.face < 0 ? 0 : tr.face;
    for (int q = 0; q < 3; ++q) c.in.bary[q] = tr.bary[q];
    c.in.tool_point = c.tp;
    for (unsigned ph = 0; ph < kPhaseCount; ++ph) {
      for (int i = 0; i < p.node_count; ++i) p.pos[i] = saved_pos[i];
      st = core_engine.tick().contact();
      if (ph == kPhaseBoardTick) tick_copy = core_engine.tick();
      const std::uint32_t t0 = now();
      const int sink = run_phase(ph, c);
      phase_counts[ph] += elapsed(t0, now());
      __asm volatile("" : : "r"(sink) : "memory");
    }
    for (int i = 0; i < p.node_count; ++i) p.pos[i] = saved_pos[i];
    (void)core_engine.step(fw::ToolState{core_engine.tip(k++), {0.0f, 0.0f, 1.0f}}, 1e-4f);
  }
  for (unsigned ph = 0; ph < kPhaseCount; ++ph) {
    semihost::write("PHASE variant=");
    semihost::write(variant_name(pv));
    print_case(phase_name(ph), nodes, phase_counts[ph], empty, milli_ipc, "");
  }
  semihost::write("PHASESTATS variant=");
  semihost::write(variant_name(pv));
  semihost::write(" nodes=");
  semihost::write_u32(static_cast<std::uint32_t>(nodes));
  semihost::write(" node_updates_per_tick=");
  semihost::write_fixed(c.nodes_moved * 1000u / kIterations);
  semihost::write("\n");
}

// The patch sizes of the boards' engine cases (the protocol's capacity is 32 nodes).
constexpr int kBoardNodes[] = {7, 16, 32};
// Ticks the boards' engine runs on a freshly loaded sheet before it is measured or traced: the steady
// pressing, not the first touch.
constexpr int kBoardSettleTicks = 400;

// One boards'-engine case up to its measured ticks: load the sheet of `nodes` nodes, settle into contact.
// Shared by the `cycles` measurement (run_board_cases) and the `trace` scenario (run_trace_bench).
[[gnu::noinline]] bool settle_board_case(BoardEngineBench& board, fw::FirmwareApp& app, int nodes, unsigned& k,
                                         bool friction = false) {
  if (!board.configure(nodes, false, friction)) return false;
  k = 0;
  for (int i = 0; i < kBoardSettleTicks; ++i) {
    app.on_host_traffic();
    (void)app.tick(fw::ToolState{board.tip(k++), {0.0f, 0.0f, 1.0f}});
  }
  return true;
}

// The boards' engine behind the app (see run_cycle_bench). Not inlined: keeps run_cycle_bench's frame small.
[[gnu::noinline]] void run_board_cases(BoardEngineBench& board, fw::PatchContactEngine& board_engine,
                                       const fw::BuildInfo& build, std::uint64_t empty, std::uint64_t milli_ipc) {
  static fw::FirmwareApp board_app(board_engine, build);
  board_app.boot(true);
  board_app.command(fw::Command::kArm);
  for (int nodes : kBoardNodes) {
    unsigned k = 0;
    if (!settle_board_case(board, board_app, nodes, k)) {
      semihost::write("CYCLES case=board_NOT_LOADED nodes=0 instr_per_tick=0.000\n");
      continue;
    }
    const std::uint64_t c = measure(
        [&] {
          board_app.on_host_traffic();
          (void)board_app.tick(fw::ToolState{board.tip(k++), {0.0f, 0.0f, 1.0f}});
        },
        kIterations);
    print_case(board_app.state() == fw::State::kInContact ? "board_engine" : "board_NOT_IN_CONTACT", nodes, c, empty,
               milli_ipc);
  }
  // The same at 32 nodes on a face with friction and a sliding press: what block 650's friction and the tool
  // velocity estimate add (a frictionless patch skips both).
  unsigned k = 0;
  if (settle_board_case(board, board_app, 32, k, true)) {
    const std::uint64_t c = measure(
        [&] {
          board_app.on_host_traffic();
          (void)board_app.tick(fw::ToolState{board.tip(k++), {0.0f, 0.0f, 1.0f}});
        },
        kIterations);
    print_case(board_app.state() == fw::State::kInContact ? "board_engine_friction" : "board_NOT_IN_CONTACT", 32, c,
               empty, milli_ipc);
  }
}

void start_systick() {
  systick::ctrl() = 0;
  systick::load() = systick::kMaxReload;
  systick::val() = 0;
  systick::ctrl() = systick::kEnable | systick::kClkSourceCpu;
}

// Calibration: instructions per SysTick count (x1000), from `reps` runs of a loop of known length.
std::uint64_t calibrate(int reps, const char* tag) {
  const std::uint64_t cal_counts = measure([] { known_loop(); }, reps);
  const std::uint64_t milli_ipc =
      kKnownLoopInstructions * static_cast<std::uint64_t>(reps) * 1000u / (cal_counts == 0 ? 1u : cal_counts);
  semihost::write(tag);
  semihost::write(" instr_per_count=");
  semihost::write_fixed(milli_ipc);
  semihost::write("\n");
  return milli_ipc;
}

}  // namespace

int run_cycle_bench(fw::PatchContactEngine& board_engine) {
  start_systick();
  const std::uint64_t milli_ipc = calibrate(50, "CAL");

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
  // The board's one tick (patch store + block 540 face tracking + events + method 600, sticky node) through the
  // app, under each row's parameters.
  static CoreContactEngine core_engine;
  static fw::FirmwareApp core_app(core_engine, build);
  core_app.boot(true);
  core_app.command(fw::Command::kArm);
  constexpr LoopVariant kTimed[] = {LoopVariant::kFullLoop50, LoopVariant::kOnePass50, LoopVariant::kOnePass1,
                                    LoopVariant::kBudget4, LoopVariant::kBudget4Lean, LoopVariant::kBudget3Lean,
                                    LoopVariant::kBudget2Lean, LoopVariant::kBudget2Inner};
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
  // The tick the boards run: app/PatchContactEngine with its board_params behind the app, the sheets loaded
  // through its download path. Same trajectory and settling as the core cases above.
  static BoardEngineBench board(board_engine);
  run_board_cases(board, board_engine, build, empty, milli_ipc);
  // Phases of the configuration the boards run (PatchContactEngine::board_params: 2 lean node updates, passes in
  // the ruler order) and of the 4- and 3-update lean paths in level order, same trajectory.
  for (const LoopVariant pv : {LoopVariant::kBudget4Lean, LoopVariant::kBudget3Lean, LoopVariant::kBudget2Inner}) {
    for (int nodes : {7, 16, 32, 64}) run_phases(core_engine, pv, nodes, empty, milli_ipc);
  }
  // Error of each per-tick configuration against a converged solve on the same patch and trajectory
  // (untimed): the force on the hand of every tick from the first touch, RMS and max over kErrTicks. The force as
  // the boards render it (the normal component, [0095]), and at 32 nodes also the whole vector (scenes *-vector).
  for (const core::ForceRendering rendering : {core::ForceRendering::kNormal, core::ForceRendering::kVector}) {
    const bool vector = rendering == core::ForceRendering::kVector;
    (void)board_engine.set_force_rendering(rendering);
    for (int stiff = 0; stiff < 2; ++stiff) {
      // (64 nodes left out: its converged reference costs minutes of QEMU time per run.)
      for (int nodes : {7, 16, 32}) {
        if ((stiff == 1 || vector) && nodes != 32) continue;
        core_engine.configure(nodes, LoopVariant::kReference, stiff == 1, rendering);
        float peak = 0.0f;
        for (unsigned k = 0; k < kErrTicks; ++k) {
          g_ref[k] = core_engine.step(fw::ToolState{core_engine.tip(k), {0.0f, 0.0f, 1.0f}}, 1e-4f).force;
          peak = peak > core::norm(g_ref[k]) ? peak : core::norm(g_ref[k]);
        }
        for (int vi = 0; vi <= static_cast<int>(sizeof(kTimed) / sizeof(kTimed[0])); ++vi) {
          const bool on_board = vi == static_cast<int>(sizeof(kTimed) / sizeof(kTimed[0]));
          const LoopVariant variant = on_board ? LoopVariant::kReference : kTimed[vi];
          if (on_board) {
            if (!board.configure(nodes, stiff == 1)) continue;
          } else {
            core_engine.configure(nodes, variant, stiff == 1, rendering);
          }
          float sum2 = 0.0f, worst = 0.0f;
          bool finite = true;
          for (unsigned k = 0; k < kErrTicks; ++k) {
            const core::Vec3<float> f =
                on_board ? board.engine().step(fw::ToolState{board.tip(k), {0.0f, 0.0f, 1.0f}}, 1e-4f).force
                         : core_engine.step(fw::ToolState{core_engine.tip(k), {0.0f, 0.0f, 1.0f}}, 1e-4f).force;
            finite = finite && core::is_finite(f);
            const float e = core::norm(f - g_ref[k]);
            sum2 += e * e;
            worst = worst > e ? worst : e;
          }
          const float rms = __builtin_sqrtf(sum2 / static_cast<float>(kErrTicks));
          semihost::write("FORCEERR case=");
          semihost::write(on_board ? "board_engine" : variant_name(variant));
          semihost::write(stiff == 1 ? " scene=stiff" : " scene=normal");
          if (vector) semihost::write("-vector");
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
  }
  (void)board_engine.set_force_rendering(core::ForceRendering::kNormal);
  systick::ctrl() = 0;
  return 0;
}

int run_trace_bench(fw::PatchContactEngine& board_engine, int ticks) {
  start_systick();
  // 4 runs (80k instructions) instead of the cycles scenario's 50: everything here is in the trace log.
  const std::uint64_t milli_ipc = calibrate(4, "TRACECAL");
  const fw::BuildInfo build{0, 0, 10000};
  static BoardEngineBench board(board_engine);
  static fw::FirmwareApp app(board_engine, build);
  app.boot(true);
  app.command(fw::Command::kArm);
  for (int nodes : kBoardNodes) {
    unsigned k = 0;
    if (!settle_board_case(board, app, nodes, k)) {
      semihost::write("TRACE nodes=0 loaded=0\n");
      continue;
    }
    const std::uint32_t t0 = now();
    trace_window_begin(nodes);
    for (int t = 0; t < ticks; ++t) {
      app.on_host_traffic();
      (void)app.tick(fw::ToolState{board.tip(k++), {0.0f, 0.0f, 1.0f}});
    }
    trace_window_end();
    const std::uint64_t counts = elapsed(t0, now());
    semihost::write("TRACE nodes=");
    semihost::write_u32(static_cast<std::uint32_t>(nodes));
    semihost::write(" ticks=");
    semihost::write_u32(static_cast<std::uint32_t>(ticks));
    semihost::write(" in_contact=");
    semihost::write(app.state() == fw::State::kInContact ? "1" : "0");
    semihost::write(" systick_instr_per_tick=");
    semihost::write_fixed(counts * milli_ipc / static_cast<std::uint64_t>(ticks));
    semihost::write("\n");
  }
  systick::ctrl() = 0;
  return 0;
}

}  // namespace hapticsim::bench

// Empty, never inlined, never merged with each other (different asm text): the trace tool keeps the PCs
// executed between a return from trace_window_begin and the entry of trace_window_end.
extern "C" [[gnu::noinline]] void trace_window_begin(int nodes) {
  __asm volatile("@ trace_window_begin" : : "r"(nodes) : "memory");
}
extern "C" [[gnu::noinline]] void trace_window_end() { __asm volatile("@ trace_window_end" ::: "memory"); }
