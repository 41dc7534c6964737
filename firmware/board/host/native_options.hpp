// Command line of hapticsim-board-native. Parsing is pure (no I/O, no exit) so that the usage rules are
// tested; main() prints the message and chooses the exit status.
#pragma once

#include <cstdint>
#include <string>

namespace hapticsim::board::native {

struct Options {
  std::string bus_host = "127.0.0.1";  // the virtual bus (socketcand protocol); loopback only
  std::uint16_t bus_port = 0;          // required
  std::string channel = "can0";
  bool classic = false;                // protocol profile: CAN FD (default) or classic CAN
  std::string sensor_host = "127.0.0.1";
  std::uint16_t sensor_port = 0;       // 0: a free port, printed on the ready line
  std::uint32_t max_catchup = 100;     // ticks run back to back after a late wake-up, beyond that skipped
  double connect_timeout_s = 10.0;     // wait for the bus at start-up
  double duration_s = 0.0;             // 0: until SIGINT/SIGTERM
  double stats_period_s = 0.0;         // 0: statistics only at exit
};

enum class ParseResult : std::uint8_t { kRun, kHelp, kError };

// On kError `error` holds one line naming the option, the value and what was expected.
ParseResult parse_options(int argc, const char* const* argv, Options* out, std::string* error);

// The --help text.
const char* usage();

}  // namespace hapticsim::board::native
