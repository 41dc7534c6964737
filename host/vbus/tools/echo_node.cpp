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

namespace {
volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }
}  // namespace

int main(int argc, char** argv) {
  using namespace hapticsim::transport;
  SocketcandConfig cfg;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string_view a = argv[i];
    if (a == "--port") {
      cfg.port = static_cast<std::uint16_t>(std::strtoul(argv[i + 1], nullptr, 10));
    } else if (a == "--channel") {
      cfg.channel = argv[i + 1];
    } else {
      std::fprintf(stderr, "hapticsim-vbus-echo: unknown option '%s'\n", argv[i]);
      return 2;
    }
  }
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
