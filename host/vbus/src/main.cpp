// hapticsim-vbus: the virtual CAN bus server (see README.md next to this directory).
//
//   hapticsim-vbus [--host 127.0.0.1] [--port 0] [--channels can0,can1:500000:2000000]
//                  [--bitrate 1000000] [--data-bitrate 5000000] [--stuffing exact|worst|none]
//                  [--queue 1024] [--echo] [--seed N] [--settle-us 50000] [--no-auto-recover]
// Prints "VBUS_PORT=<port>" on stdout once it listens (port 0 picks a free one), then serves until SIGINT/SIGTERM.
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <string_view>

#include "hapticsim/cli.hpp"
#include "transport/socketcand_codec.hpp"
#include "vbus/control.hpp"
#include "vbus/server.hpp"

namespace {

hapticsim::vbus::Server* g_server = nullptr;

void on_signal(int) {
  if (g_server != nullptr) g_server->stop();
}

[[noreturn]] void usage_error(const std::string& msg) {
  hapticsim::cli::usage_error("hapticsim-vbus", msg);
}

std::uint64_t parse_number(std::string_view opt, std::string_view value, std::uint64_t lo, std::uint64_t hi) {
  std::uint64_t v = 0;
  if (!hapticsim::transport::socketcand::parse_dec(value, v) || v < lo || v > hi) {
    usage_error("option " + std::string(opt) + " value '" + std::string(value) + "': expected an integer " +
                std::to_string(lo) + ".." + std::to_string(hi));
  }
  return v;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace hapticsim::vbus;
  ServerConfig cfg;
  std::string channels = "can0";
  BusTiming timing;
  for (int i = 1; i < argc; ++i) {
    const std::string_view a = argv[i];
    const auto value = [&]() -> std::string_view {
      if (i + 1 >= argc) usage_error("option " + std::string(a) + " needs a value");
      return argv[++i];
    };
    if (a == "--help" || a == "-h") {
      std::puts(
          "hapticsim-vbus: virtual CAN bus server (socketcand protocol) on loopback\n"
          "  --host H            127.0.0.1 (default) or ::1\n"
          "  --port P            TCP port, 0 = a free one (default 0); printed as VBUS_PORT=P\n"
          "  --channels LIST     comma-separated NAME[:BITRATE[:DATA_BITRATE]] (default can0)\n"
          "  --bitrate B         default nominal bitrate, bit/s; 0 = ideal bus without timing (default 1000000)\n"
          "  --data-bitrate B    default CAN FD data bitrate, bit/s (default 5000000)\n"
          "  --stuffing MODE     exact | worst | none (default exact)\n"
          "  --queue N           transmit queue per node, frames (default 1024)\n"
          "  --echo              deliver each frame to its sender too (default off; per client: < vbus_echo on >)\n"
          "  --seed N            fault injection random seed (default 1)\n"
          "  --settle-us U       hold frames this long after < rawmode > is answered (default 50000)\n"
          "  --no-auto-recover   bus-off nodes stay off until < vbus_node CH node=N recover >\n"
          "Prints VBUS_PORT=P on stdout once it listens; serves until SIGINT or SIGTERM.\n"
          "exit status: 0 stopped by a signal, 1 cannot listen (port in use), 2 bad command line (one line on "
          "stderr).");
      return 0;
    }
    if (a == "--host") {
      cfg.host = value();
      if (cfg.host != "127.0.0.1" && cfg.host != "::1") {
        usage_error("option --host value '" + cfg.host + "': the virtual bus binds loopback only, expected 127.0.0.1 or ::1");
      }
    } else if (a == "--port") {
      cfg.port = static_cast<std::uint16_t>(parse_number(a, value(), 0, 65535));
    } else if (a == "--channels") {
      channels = value();
    } else if (a == "--bitrate") {
      timing.nominal_bps = static_cast<std::uint32_t>(parse_number(a, value(), 0, 1'000'000));
    } else if (a == "--data-bitrate") {
      timing.data_bps = static_cast<std::uint32_t>(parse_number(a, value(), 1, 20'000'000));
    } else if (a == "--stuffing") {
      const std::string_view v = value();
      if (!parse_stuffing(v, timing.stuffing)) {
        usage_error("option --stuffing value '" + std::string(v) + "': expected exact, worst or none");
      }
    } else if (a == "--queue") {
      cfg.options.queue_capacity = parse_number(a, value(), 1, 1u << 20);
    } else if (a == "--echo") {
      cfg.echo_default = true;
    } else if (a == "--seed") {
      cfg.options.seed = parse_number(a, value(), 0, UINT64_MAX);
    } else if (a == "--settle-us") {
      cfg.settle_ns = static_cast<std::int64_t>(parse_number(a, value(), 0, 10'000'000)) * 1000;
    } else if (a == "--no-auto-recover") {
      cfg.options.auto_recover = false;
    } else {
      usage_error("unknown option '" + std::string(a) + "'");
    }
  }
  // NAME[:BITRATE[:DATA_BITRATE]] per channel; the global bitrates fill what is not given.
  std::size_t b = 0;
  std::size_t index = 0;
  while (b <= channels.size()) {
    std::size_t e = channels.find(',', b);
    if (e == std::string::npos) e = channels.size();
    const std::string item = channels.substr(b, e - b);
    ChannelSpec spec;
    spec.timing = timing;
    std::size_t c1 = item.find(':');
    spec.name = item.substr(0, c1);
    if (spec.name.empty() || spec.name.find_first_of(" <>") != std::string::npos) {
      usage_error("option --channels element " + std::to_string(index) + " '" + item +
                  "': expected NAME[:BITRATE[:DATA_BITRATE]] with a non-empty name without spaces or <>");
    }
    if (c1 != std::string::npos) {
      const std::size_t c2 = item.find(':', c1 + 1);
      spec.timing.nominal_bps = static_cast<std::uint32_t>(
          parse_number("--channels " + spec.name + " bitrate", item.substr(c1 + 1, c2 - c1 - 1), 0, 1'000'000));
      if (c2 != std::string::npos) {
        spec.timing.data_bps = static_cast<std::uint32_t>(
            parse_number("--channels " + spec.name + " data bitrate", item.substr(c2 + 1), 1, 20'000'000));
      }
    }
    for (const ChannelSpec& other : cfg.channels) {
      if (other.name == spec.name) usage_error("option --channels: channel '" + spec.name + "' given twice");
    }
    cfg.channels.push_back(spec);
    b = e + 1;
    ++index;
  }

  Server server(cfg);
  std::string error;
  if (!server.start(error)) {
    std::fprintf(stderr, "hapticsim-vbus: %s\n", error.c_str());
    return 1;
  }
  g_server = &server;
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  std::signal(SIGPIPE, SIG_IGN);
  std::printf("VBUS_PORT=%u\n", static_cast<unsigned>(server.port()));
  std::fflush(stdout);
  server.run();
  g_server = nullptr;
  return 0;
}
