// hapticsim-board-native: the firmware application on the host, attached to the virtual CAN bus, ticking in
// real time (native_board.hpp says what stands in for which peripheral; native_options.cpp the command line).
//
// The loop is the boards' split between the tick interrupt and the main loop, in one thread: wait for the next
// tick deadline (absolute CLOCK_MONOTONIC sleep), serve the bus and the sensor link, run the due ticks
// (TickScheduler: a late wake-up catches up to --max-catchup ticks back to back, overruns counted), then move
// the ticks' frames to the bus. Inputs are served before the ticks they precede in wall time, so a late
// wake-up never makes the watchdog see host silence that was not there.
#include <sys/prctl.h>
#include <time.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>

#include "app/build_info.hpp"
#include "host/heap_guard.hpp"
#include "host/native_board.hpp"
#include "host/native_options.hpp"
#include "host/sensor_server.hpp"
#include "host/tick_scheduler.hpp"
#include "transport/socketcand_client.hpp"

namespace hn = hapticsim::board::native;
namespace fw = hapticsim::fw;
namespace tr = hapticsim::transport;

namespace {

std::atomic<bool> g_stop{false};

void on_signal(int) { g_stop.store(true); }

std::int64_t mono_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

void sleep_until(std::int64_t ns) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(ns / 1'000'000'000);
  ts.tv_nsec = static_cast<long>(ns % 1'000'000'000);
  // EINTR (a signal) just ends the wait early; the loop looks at the clock and the stop flag again.
  (void)clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
}

void print_stats(const char* tag, const hn::TickStats& t, const hn::NativeBoard& b, const hn::SensorServer& s,
                 double seconds) {
  const fw::BusCounters& c = b.endpoint().counters();
  const hn::StubActuator& a = b.actuator();
  std::printf("%s ticks=%llu overruns=%llu skipped=%llu max_late_us=%.1f wall_s=%.3f device_ticks=%u "
              "bus_rx=%u bus_rx_errors=%u bus_tx=%u bus_tx_dropped=%u pose_samples=%u pose_errors=%u "
              "sensor_clients=%u force_n=%.4f,%.4f,%.4f max_force_n=%.4f force_ticks=%llu state=%u faults=0x%x\n",
              tag, static_cast<unsigned long long>(t.ticks), static_cast<unsigned long long>(t.overruns),
              static_cast<unsigned long long>(t.skipped), static_cast<double>(t.max_late_ns) / 1000.0, seconds,
              b.app().uptime_ticks(), c.rx_frames, c.rx_errors, c.tx_frames, c.tx_dropped, b.pose_samples(),
              b.pose_errors(), s.clients(), static_cast<double>(a.force.x), static_cast<double>(a.force.y),
              static_cast<double>(a.force.z), static_cast<double>(a.max_force_n),
              static_cast<unsigned long long>(a.nonzero), static_cast<unsigned>(b.app().state()),
              static_cast<unsigned>(b.app().fault_flags()));
  std::fflush(stdout);
}

void report_self_test(const char* name, bool ok) {
  if (!ok) std::fprintf(stderr, "hapticsim-board-native: self test FAILED: %s\n", name);
}

}  // namespace

int main(int argc, char** argv) {
  hn::Options opt;
  std::string error;
  switch (hn::parse_options(argc, argv, &opt, &error)) {
    case hn::ParseResult::kHelp:
      std::fputs(hn::usage(), stdout);
      return 0;
    case hn::ParseResult::kError:
      std::fprintf(stderr, "hapticsim-board-native: %s\n", error.c_str());
      return 2;
    case hn::ParseResult::kRun:
      break;
  }

  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  std::signal(SIGPIPE, SIG_IGN);
  // The default timer slack (50 us) is half a tick period: wake-ups would be that late as a rule.
  (void)prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);

  hn::SensorServer sensor;
  if (!sensor.open(opt.sensor_host, opt.sensor_port, &error)) {
    std::fprintf(stderr, "hapticsim-board-native: %s\n", error.c_str());
    return 1;
  }
  tr::SocketcandConfig cfg;
  cfg.host = opt.bus_host;
  cfg.port = opt.bus_port;
  cfg.channel = opt.channel;
  tr::SocketcandClient client(cfg);
  if (!client.wait_ready(std::chrono::nanoseconds(static_cast<std::int64_t>(opt.connect_timeout_s * 1e9)))) {
    std::fprintf(stderr, "hapticsim-board-native: bus %s:%u channel %s: %s (%s)\n", opt.bus_host.c_str(),
                 static_cast<unsigned>(opt.bus_port), opt.channel.c_str(),
                 client.refused() ? "the bus refused" : "not ready after --connect-timeout",
                 client.last_error().empty() ? "no answer" : client.last_error().c_str());
    return 1;
  }

  // Start-up (heap allowed): the board, with its patch buffers, is one allocation.
  auto board = std::make_unique<hn::NativeBoard>(
      client, opt.classic ? hapticsim::protocol::Profile::kClassic : hapticsim::protocol::Profile::kFd);
  const int failures = board->boot(report_self_test);
  const std::uint32_t tick_hz = fw::firmware_build_info().tick_rate_hz;
  std::printf("NATIVE_READY bus=%s:%u/%s sensor_port=%u tick_hz=%u self_test_failures=%d\n", opt.bus_host.c_str(),
              static_cast<unsigned>(opt.bus_port), opt.channel.c_str(), static_cast<unsigned>(sensor.port()), tick_hz,
              failures);
  std::fflush(stdout);

  const std::int64_t start = mono_ns();
  const std::int64_t end = opt.duration_s > 0.0 ? start + static_cast<std::int64_t>(opt.duration_s * 1e9) : INT64_MAX;
  const std::int64_t stats_period = static_cast<std::int64_t>(opt.stats_period_s * 1e9);
  std::int64_t next_stats = stats_period > 0 ? start + stats_period : INT64_MAX;
  hn::TickScheduler sched(start, 1'000'000'000 / static_cast<std::int64_t>(tick_hz), opt.max_catchup);
  auto on_sensor = [](void* ctx, const hapticsim::protocol::Frame& f) {
    static_cast<hn::NativeBoard*>(ctx)->on_sensor_frame(f);
  };

  while (!g_stop.load()) {
    const std::int64_t deadline = sched.next_deadline_ns();
    if (mono_ns() < deadline) sleep_until(deadline);
    const std::int64_t now = mono_ns();
    if (now >= end) break;
    board->serve_bus();
    sensor.poll(on_sensor, board.get());
    const std::uint32_t due = sched.due(now);
    for (std::uint32_t i = 0; i < due; ++i) {
      board->tick();
      hapticsim::protocol::Frame ack{};
      if (board->take_pose_ack(&ack)) sensor.send(ack);
    }
    board->flush_bus();
    if (now >= next_stats) {
      next_stats += stats_period;
      print_stats("NATIVE_STATS", sched.stats(), *board, sensor, static_cast<double>(now - start) / 1e9);
    }
  }
  print_stats("NATIVE_STATS final", sched.stats(), *board, sensor, static_cast<double>(mono_ns() - start) / 1e9);
  return 0;
}
