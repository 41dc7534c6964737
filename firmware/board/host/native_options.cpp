#include "host/native_options.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <string_view>

namespace hapticsim::board::native {
namespace {

bool loopback(std::string_view h) { return h == "127.0.0.1" || h == "::1"; }

bool parse_u64(std::string_view s, unsigned long long lo, unsigned long long hi, unsigned long long* out) {
  if (s.empty() || s.size() > 20) return false;
  for (const char c : s) {
    if (c < '0' || c > '9') return false;
  }
  const std::string copy(s);
  errno = 0;
  char* end = nullptr;
  const unsigned long long v = std::strtoull(copy.c_str(), &end, 10);
  if (errno != 0 || end == nullptr || *end != '\0' || v < lo || v > hi) return false;
  *out = v;
  return true;
}

bool parse_seconds(std::string_view s, double lo, double hi, double* out) {
  if (s.empty() || s.size() > 32) return false;
  const std::string copy(s);
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(copy.c_str(), &end);
  if (errno != 0 || end == nullptr || *end != '\0' || !std::isfinite(v) || v < lo || v > hi) return false;
  *out = v;
  return true;
}

}  // namespace

const char* usage() {
  return "usage: hapticsim-board-native --bus-port PORT [options]\n"
         "\n"
         "The firmware application (firmware/app: FirmwareApp, BusEndpoint, PatchContactEngine) built for the\n"
         "host: a board on the virtual CAN bus whose fast loop ticks in real time at the build's tick rate.\n"
         "The tool pose arrives on the sensor link (firmware/board/qemu-mps2-an386/SENSOR_LINK.md) served on a\n"
         "loopback TCP port; the commanded force goes to a stub actuator that records it.\n"
         "\n"
         "options:\n"
         "  --bus-port PORT         virtual bus (socketcand) TCP port, 1..65535 (required)\n"
         "  --bus-host ADDR         its address, 127.0.0.1 or ::1 (default 127.0.0.1)\n"
         "  --channel NAME          bus channel (default can0)\n"
         "  --profile fd|classic    protocol profile: CAN FD or classic CAN frames (default fd)\n"
         "  --sensor-port PORT      sensor-link TCP port to listen on, 0..65535; 0 = a free one (default 0)\n"
         "  --sensor-host ADDR      its address, 127.0.0.1 or ::1 (default 127.0.0.1)\n"
         "  --max-catchup TICKS     ticks run back to back after a late wake-up, 1..100000; ticks owed\n"
         "                          beyond it are skipped and counted (default 100)\n"
         "  --connect-timeout S     seconds to wait for the bus at start-up, 0.1..600 (default 10)\n"
         "  --duration S            seconds to run, 0 = until SIGINT/SIGTERM (default 0)\n"
         "  --stats-period S        seconds between statistics lines on stdout, 0 = only at exit (default 0)\n"
         "  -h, --help              this text\n"
         "\n"
         "stdout: one line `NATIVE_READY bus=HOST:PORT/CHANNEL sensor_port=PORT tick_hz=N` once the bus link is up,\n"
         "then `NATIVE_STATS ticks= overruns= skipped= max_late_us= ...` (overruns: ticks started one period or\n"
         "more late; skipped: ticks owed beyond --max-catchup).\n"
         "exit status: 0 stopped by a signal or after --duration; 1 the bus or the sensor port could not be\n"
         "opened; 2 bad usage; 3 the firmware allocated from the heap (a firmware rule is broken).\n";
}

ParseResult parse_options(int argc, const char* const* argv, Options* out, std::string* error) {
  Options o;
  bool have_bus_port = false;
  for (int i = 1; i < argc; ++i) {
    const std::string_view a = argv[i];
    if (a == "-h" || a == "--help") return ParseResult::kHelp;
    std::string_view name = a;
    std::string_view value;
    bool inline_value = false;
    if (const auto eq = a.find('='); a.starts_with("--") && eq != std::string_view::npos) {
      name = a.substr(0, eq);
      value = a.substr(eq + 1);
      inline_value = true;
    }
    const bool known = name == "--bus-port" || name == "--bus-host" || name == "--channel" || name == "--profile" ||
                       name == "--sensor-port" || name == "--sensor-host" || name == "--max-catchup" ||
                       name == "--connect-timeout" || name == "--duration" || name == "--stats-period";
    if (!known) {
      *error = "unknown option '" + std::string(a) + "' (see --help)";
      return ParseResult::kError;
    }
    if (!inline_value) {
      if (i + 1 >= argc) {
        *error = std::string(name) + ": missing value (see --help)";
        return ParseResult::kError;
      }
      value = argv[++i];
    }
    const auto bad = [&](const char* expected) {
      *error = std::string(name) + " '" + std::string(value) + "': expected " + expected;
      return ParseResult::kError;
    };
    unsigned long long u = 0;
    if (name == "--bus-port") {
      if (!parse_u64(value, 1, 65535, &u)) return bad("a TCP port 1..65535");
      o.bus_port = static_cast<std::uint16_t>(u);
      have_bus_port = true;
    } else if (name == "--sensor-port") {
      if (!parse_u64(value, 0, 65535, &u)) return bad("a TCP port 0..65535 (0: a free one)");
      o.sensor_port = static_cast<std::uint16_t>(u);
    } else if (name == "--bus-host" || name == "--sensor-host") {
      if (!loopback(value)) return bad("a loopback address, 127.0.0.1 or ::1");
      (name == "--bus-host" ? o.bus_host : o.sensor_host) = std::string(value);
    } else if (name == "--channel") {
      if (value.empty() || value.size() > 32 || value.find_first_of(" <>\t") != std::string_view::npos) {
        return bad("a channel name of 1..32 characters without spaces or '<' '>'");
      }
      o.channel = std::string(value);
    } else if (name == "--profile") {
      if (value != "fd" && value != "classic") return bad("fd or classic");
      o.classic = value == "classic";
    } else if (name == "--max-catchup") {
      if (!parse_u64(value, 1, 100000, &u)) return bad("a tick count 1..100000");
      o.max_catchup = static_cast<std::uint32_t>(u);
    } else if (name == "--connect-timeout") {
      if (!parse_seconds(value, 0.1, 600.0, &o.connect_timeout_s)) return bad("seconds, 0.1..600");
    } else if (name == "--duration") {
      if (!parse_seconds(value, 0.0, 1.0e7, &o.duration_s)) return bad("seconds, 0..1e7 (0: until a signal)");
    } else {
      if (!parse_seconds(value, 0.0, 3600.0, &o.stats_period_s)) return bad("seconds, 0..3600 (0: only at exit)");
    }
  }
  if (!have_bus_port) {
    *error = "--bus-port is required (the virtual bus's TCP port; see --help)";
    return ParseResult::kError;
  }
  *out = o;
  return ParseResult::kRun;
}

}  // namespace hapticsim::board::native
