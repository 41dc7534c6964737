// hapticsim-vbus-echo: a C++ node for cross-language tests. It connects with the socketcand client transport
// and answers every frame it receives with the same frame (format, flags and data) one identifier higher.
// It keeps running across server restarts (the transport reconnects) until SIGTERM/SIGINT.
//   hapticsim-vbus-echo --port P [--channel can0]
// Prints "ECHO_READY" each time the link becomes ready.
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>
#include <array>
#include <chrono>

#include "transport/socketcand_client.hpp"
#include "hapticsim/cli.hpp"

namespace {
volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }
}  // namespace

int main(int argc, char** argv) {
  using namespace hapticsim::transport;
  constexpr const char* kProg = "hapticsim-vbus-echo";
  hapticsim::cli::help_on_request(argc, argv,
                                  "usage: hapticsim-vbus-echo --port P [--channel can0]\n"
                                  "A node on the virtual bus (127.0.0.1) answering every frame with the same frame one identifier\n"
                                  "higher; prints ECHO_READY each time the link is ready, reconnects, stops on SIGINT/SIGTERM.\n"
                                  "  --port P       the bus's TCP port, 1..65535; required\n"
                                  "  --channel CH   bus channel (default can0)\n"
                                  "exit status: 0 stopped by a signal, 2 bad command line (one line on stderr).\n");
  SocketcandConfig cfg;
  cfg.port = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string_view a = argv[i];
    if (a != "--port" && a != "--channel") hapticsim::cli::usage_error(kProg, "unknown option '" + std::string(a) + "'");
    if (i + 1 >= argc) hapticsim::cli::usage_error(kProg, std::string(a) + ": expected a value after it");
    const std::string_view v = argv[++i];
    if (a == "--port") {
      cfg.port = static_cast<std::uint16_t>(hapticsim::cli::number(kProg, a, v, 1, 65535));
    } else {
      cfg.channel = std::string(v);
    }
  }
  if (cfg.port == 0) hapticsim::cli::usage_error(kProg, "--port: required (the port hapticsim-vbus printed)");
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  SocketcandClient client(cfg);
  LinkState last = LinkState::kDisconnected;
  std::array<CanFrame, 64> buf{};
  while (g_stop == 0) {
    client.poll(std::chrono::milliseconds(20));
    if (client.state() != last) {
      last = client.state();
      if (last == LinkState::kReady) {
        std::puts("ECHO_READY");
        std::fflush(stdout);
      }
    }
    const std::size_t n = client.receive(buf);
    for (std::size_t i = 0; i < n; ++i) {
      CanFrame f = buf[i];
      f.id = (f.id + 1) & (f.extended() ? kMaxExtendedId : kMaxStandardId);
      f.flags = static_cast<std::uint8_t>(f.flags & ~kFlagEsi);
      client.send(f);
    }
  }
  return 0;
}
