// The QEMU mps2-an386 image. The scenario comes from the semihosting command line
// (qemu ... -semihosting-config enable=on,target=native,arg=<scenario>):
//   selftest (default) the on-target self check; exit status = number of failed checks
//   fault              executes an undefined instruction: the fault handler must zero the outputs (exit 101)
//   heap               calls malloc: the heap trap must fire (exit 102)
//   stack              recurses without bound: the overflow must end in the fault handler (exit 101)
//   cycles             the fast-loop cost measurement (CYCLES lines for firmware/tools/fw_report.py)
//   trace[=K]          the boards' engine cases of `cycles`, K ticks each (default 20) between two marker calls,
//                      for QEMU's exec log (firmware/tools/cycle_model.py)
//   run                the 10 kHz fast loop forever (SysTick); CAN frames over UART0 in the virtual bus's
//                      framing (software in the loop, with hapticsim.vbus.uart_bridge on the other end), tool
//                      poses over UART1 (SENSOR_LINK.md; the bench plays the mechanism and the hand)
//   lockstep           as run, but the fast loop ticks only when the host says so (`command step N` runs N
//                      ticks, then answers): deterministic time for tests, whatever QEMU's speed
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "app/build_info.hpp"
#if HAPTICSIM_HAVE_PROTOCOL
#include "app/bus_endpoint.hpp"
#include "app/pose_sample.hpp"
#include "app/uart_frame_link.hpp"
#endif
#include "app/patch_contact_engine.hpp"
#include "app/firmware_app.hpp"
#include "app/self_test.hpp"
#include "app/stack_guard.hpp"
#include "bench/cycle_bench.hpp"
#include "cortex_m/cortex_m.hpp"
#include "cortex_m/mpu_guard.hpp"
#include "cortex_m/runtime.hpp"
#include "qemu-mps2-an386/board.hpp"
#include "qemu-mps2-an386/cmsdk_uart.hpp"
#include "qemu-mps2-an386/semihosting.hpp"
#include "qemu-mps2-an386/tx_ring.hpp"

namespace hb = hapticsim::board;
namespace fw = hapticsim::fw;
namespace sh = hapticsim::board::semihost;

namespace {

int g_failures = 0;

void report(const char* name, bool ok) {
  sh::write(ok ? "SELFTEST ok   " : "SELFTEST FAIL ");
  sh::write(name);
  sh::write("\n");
  if (!ok) ++g_failures;
}

fw::PatchBuffers g_patches;  // zero-initialised: .bss
fw::PatchContactEngine g_engine(g_patches);
fw::FirmwareApp g_app(g_engine, fw::firmware_build_info());
hb::CmsdkUart g_uart(hb::kUart0Base);
volatile std::uint32_t g_app_ticks = 0;

void app_tick() {
  const fw::TickOutput o = g_app.tick(fw::ToolState{});
  for (int i = 0; i < 3; ++i) hb::g_outputs.duty[i] = o.duty.d[i];
  g_app_ticks = g_app_ticks + 1u;
}

#if HAPTICSIM_HAVE_PROTOCOL
namespace proto = hapticsim::protocol;

// The bus glue on the target: identity and a register read through the generated codec, in process (the
// UART bridge to the virtual bus replaces this loopback in the software-in-the-loop test).
bool bus_identity_roundtrip() {
  static fw::NullContactEngine engine;
  static fw::FirmwareApp app(engine, fw::firmware_build_info());
  static fw::BusEndpoint ep(app, fw::firmware_build_info(), proto::Profile::kFd);
  static proto::Frame last{};
  static int replies = 0;
  auto sink = [](void*, const proto::Frame& f) {
    last = f;
    ++replies;
  };
  auto deliver = [&](const auto& msg) {
    std::uint8_t tid = 0;
    (void)proto::send(msg, proto::Profile::kFd, tid, [&](const proto::Frame& f) { ep.on_frame(f, sink, nullptr); });
  };
  deliver(proto::IdentityRequest{proto::kProtocolVersionMajor, proto::kProtocolVersionMinor});
  proto::Identity id{};
  const bool id_ok = replies == 1 && last.id == proto::Identity::kId &&
                     proto::decode(last.bytes(), id) == proto::Error::kOk && id.features == fw::kCapabilities &&
                     id.serial == fw::firmware_build_info().build_id;
  deliver(proto::RegisterRead{proto::Register::kLoopRate, 3});
  proto::RegisterReply rep{};
  const bool reg_ok = replies == 2 && proto::decode(last.bytes(), rep) == proto::Error::kOk &&
                      rep.status == proto::RegisterStatus::kOk && rep.value == 10000u && rep.seq == 3;
  return id_ok && reg_ok && ep.counters().rx_frames == 2;
}
#endif

bool wait_ticks(std::uint32_t n) {
  const std::uint32_t start = hb::tick_count();
  // Bounded: 10k ticks of 100 us are 1 s of virtual time; the spin bound is far above that.
  for (std::uint32_t spin = 0; spin < 200'000'000u; ++spin) {
    if (hb::tick_count() - start >= n) return true;
  }
  return false;
}

int selftest() {
  sh::write("hapticsim firmware self test (qemu mps2-an386)\n");
  report("fpu_enabled", (hb::scb::cpacr() & hb::scb::kCpacrCp10Cp11Full) == hb::scb::kCpacrCp10Cp11Full);
  fw::run_self_test(report);

  g_uart.init(hb::kSysClkHz, 115200);
  g_uart.write("hapticsim-uart0-ok\n");
  report("uart0_tx", true);  // the CI script checks the bytes arrived on the host side

  g_app.boot(true);
  hb::start_tick(app_tick);
  const bool ticking = wait_ticks(20);
  report("systick_10khz_running", ticking && g_app_ticks >= 20);
  g_app.command(fw::Command::kArm);
  const bool armed = wait_ticks(10) && g_app.state() == fw::State::kReady;
  report("app_armed_in_tick", armed);
  hb::stop_tick();
  report("app_outputs_zero_without_contact", hb::g_outputs.duty[0] == 0.0f && hb::g_outputs.duty[2] == 0.0f);

  std::uint32_t rate = 0;
  const std::uint32_t caps = fw::kCapabilities;
  const std::uint32_t build = fw::firmware_build_info().build_id;
  const bool regs_ok = g_app.read_register(hapticsim::protocol::Register::kLoopRate, &rate) ==
                       hapticsim::protocol::RegisterStatus::kOk;
  report("registers_identity", regs_ok && rate == fw::firmware_build_info().tick_rate_hz);
  sh::write("BUILD_ID ");
  sh::write_hex(build);
  sh::write(" CAPABILITIES ");
  sh::write_hex(caps);
  sh::write("\n");

#if HAPTICSIM_HAVE_PROTOCOL
  report("bus_identity_and_register_read", bus_identity_roundtrip());
#endif

  const bool canary = fw::stack_canary_intact(hb::stack_canary_bottom(), hb::stack_canary_words());
  report("stack_canary_intact", canary);
  sh::write("STACK high_water_bytes=");
  sh::write_u32(static_cast<std::uint32_t>(fw::stack_high_water_bytes(hb::stack_canary_bottom(), hb::stack_canary_words())));
  sh::write(" size_bytes=");
  sh::write_u32(hb::stack_words() * 4u);
  sh::write("\n");

  sh::write(g_failures == 0 ? "SELFTEST PASSED\n" : "SELFTEST FAILED\n");
  return g_failures;
}

// Deep recursion the optimiser cannot flatten: each frame keeps a live buffer.
__attribute__((noinline)) int recurse(int depth) {
  volatile char buf[256];
  buf[0] = static_cast<char>(depth);
  // The bound is far beyond the stack (8 KiB / 256 B); it only keeps the compiler from calling this
  // infinite recursion.
  if (depth > 1'000'000) return 0;
  return recurse(depth + 1) + buf[0];
}

#if HAPTICSIM_HAVE_PROTOCOL
// Software in the loop: CAN frames cross UART0 in the framing of tools/hapticsim/vbus/UART_FRAMING.md; tool poses
// arrive on UART1 (SENSOR_LINK.md).
fw::BusEndpoint g_bus(g_app, fw::firmware_build_info(), hapticsim::protocol::Profile::kFd, &g_engine);
fw::UartFrameDecoder g_rx;
fw::UartFrameDecoder g_sensor_rx;
hb::CmsdkUart g_sensor(hb::kUart1Base);
hb::TxRing<8192> g_tx;
hb::TxRing<1024> g_sensor_tx;
// The latest pose sample, written by the main loop with the tick masked, read by the tick.
fw::ToolState g_tool{{0.0f, 0.0f, 0.0f}, {0.0f, 0.0f, 0.0f}};  // no sample yet: the engine touches nothing
std::uint32_t g_pose_seq = 0;
bool g_pose_ack_due = false;
std::uint32_t g_pose_errors = 0;

void uart_send_frame(void*, const hapticsim::protocol::Frame& f) {
  std::uint8_t wire[fw::kUartMaxWire];
  const std::size_t n = fw::uart_encode_frame(f, wire);
  if (n == 0 || !g_tx.push(wire, n)) g_bus.note_tx_dropped();
}

// One fast-loop tick with its bus output (the SysTick interrupt in `run`, the main loop in `lockstep`).
void bus_tick() {
  const fw::ToolState tool = g_tool;  // the one this tick runs on, streamed with its output
  const fw::TickOutput o = g_app.tick(tool);
  for (int i = 0; i < 3; ++i) hb::g_outputs.duty[i] = o.duty.d[i];
  g_bus.on_tick(o, tool, uart_send_frame, nullptr);
  if (g_pose_ack_due) {
    // Acknowledged after the first tick that ran on the sample: a lock-step bench can wait for it.
    g_pose_ack_due = false;
    std::uint8_t wire[fw::kUartMaxWire];
    const std::size_t n = fw::uart_encode_frame(fw::encode_pose_ack(g_pose_seq, g_app.uptime_ticks()), wire);
    (void)g_sensor_tx.push(wire, n);
  }
}

void drain(hb::CmsdkUart& uart, hb::TxRing<8192>* ring16, hb::TxRing<1024>* ring1) {
  std::uint8_t byte = 0;
  // Bounded per call so the receive side is served between bursts.
  for (int i = 0; i < 512; ++i) {
    const bool got = ring16 != nullptr ? ring16->pop(&byte) : ring1->pop(&byte);
    if (!got) return;
    uart.put(byte);
  }
}

void poll_sensor() {
  std::uint8_t byte = 0;
  while (g_sensor.get(&byte)) {
    hapticsim::protocol::Frame f{};
    if (!g_sensor_rx.push(byte, &f)) continue;
    fw::PoseSample s;
    if (fw::decode_pose_sample(f, &s) != fw::PoseError::kOk) {
      ++g_pose_errors;  // a broken sample keeps the previous pose
      continue;
    }
    hb::IrqLock lock;  // the tick reads the pose
    g_tool = s.tool;
    g_pose_seq = s.seq;
    g_pose_ack_due = true;
  }
}
#endif

[[noreturn]] void run_forever(bool lockstep) {
  g_uart.init(hb::kSysClkHz, 115200);
  g_app.boot(true);
#if HAPTICSIM_HAVE_PROTOCOL
  g_sensor.init(hb::kSysClkHz, 115200);
  g_bus.set_lockstep(lockstep);
  g_uart.put(0x00);  // a lone delimiter resynchronises the bridge's decoder after reset
  g_sensor.put(0x00);
  // In lock-step SysTick only counts time for the stack check; the fast loop runs on `command step`.
  hb::start_tick(lockstep ? nullptr : bus_tick);
#else
  (void)lockstep;
  hb::start_tick(app_tick);
#endif
  std::uint32_t last_check = 0;
  for (;;) {
    std::uint8_t byte = 0;
    while (g_uart.get(&byte)) {
#if HAPTICSIM_HAVE_PROTOCOL
      hapticsim::protocol::Frame f{};
      if (g_rx.push(byte, &f)) {
        hb::IrqLock lock;  // the app is shared with the tick interrupt
        g_bus.on_frame(f, uart_send_frame, nullptr);
      }
#else
      hb::IrqLock lock;
      g_app.on_host_traffic();  // without the protocol codec any byte counts as traffic
#endif
    }
#if HAPTICSIM_HAVE_PROTOCOL
    poll_sensor();
    if (lockstep) {
      // The owed ticks back to back, draining the Tx ring between them so no status frame is dropped.
      while (g_bus.steps_pending() > 0) {
        poll_sensor();
        bus_tick();
        while (!g_tx.empty()) drain(g_uart, &g_tx, nullptr);
        drain(g_sensor, nullptr, &g_sensor_tx);
      }
    }
    drain(g_uart, &g_tx, nullptr);
    drain(g_sensor, nullptr, &g_sensor_tx);
#endif
    if (hb::tick_count() - last_check >= 1000u) {
      last_check = hb::tick_count();
      if (!fw::stack_canary_intact(hb::stack_canary_bottom(), hb::stack_canary_words())) {
        hb::fatal(hb::FatalCause::kStackGuard, 0);
      }
    }
#if HAPTICSIM_HAVE_PROTOCOL
    if (g_tx.empty() && g_sensor_tx.empty()) hb::wfi();
#else
    hb::wfi();
#endif
  }
}

}  // namespace

int hb::board_main() {
  hb::mpu_stack_guard_enable(hb::stack_bottom());
  char cmd[64];
  const std::size_t n = sh::command_line(cmd, sizeof(cmd));
  const char* scenario = "selftest";
  if (n > 0) {
    // The command line may carry a program name first: take the last word.
    const char* last = cmd;
    for (const char* p = cmd; *p != '\0'; ++p) {
      if (*p == ' ' && p[1] != '\0') last = p + 1;
    }
    scenario = last;
  }
  hb::g_outputs.duty[0] = 0.5f;  // something to be switched off by the fault scenarios
  if (std::strcmp(scenario, "fault") == 0) {
    __asm volatile("udf #0");
  } else if (std::strcmp(scenario, "heap") == 0) {
    void* volatile p = std::malloc(16);
    sh::write(p == nullptr ? "malloc returned null\n" : "malloc returned memory\n");
    sh::exit(1);
  } else if (std::strcmp(scenario, "stack") == 0) {
    sh::exit(recurse(0) == 0 ? 1 : 2);
  } else if (std::strcmp(scenario, "cycles") == 0) {
    sh::exit(hapticsim::bench::run_cycle_bench(g_engine));
  } else if (std::strncmp(scenario, "trace", 5) == 0 && (scenario[5] == '\0' || scenario[5] == '=')) {
    int ticks = 0;
    for (const char* p = scenario + 5 + (scenario[5] == '=' ? 1 : 0); *p >= '0' && *p <= '9' && ticks < 100000; ++p) {
      ticks = ticks * 10 + (*p - '0');
    }
    sh::exit(hapticsim::bench::run_trace_bench(g_engine, ticks > 0 ? ticks : 20));
  } else if (std::strcmp(scenario, "run") == 0) {
    run_forever(false);
  } else if (std::strcmp(scenario, "lockstep") == 0) {
    run_forever(true);
  }
  hb::g_outputs.duty[0] = 0.0f;
  sh::exit(selftest());
}
