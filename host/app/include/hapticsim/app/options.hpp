// Command line of the `hapticsim` host application.
#pragma once
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace hapticsim::app {

struct Options {
  std::string scene = "host/scenes/default.toml";
  // socketcand://HOST:PORT/CHANNEL (the virtual bus or a real socketcand) or socketcan://IFACE.
  std::string bus;
  std::string profile = "fd";       // fd | classic
  std::string tool;                 // scene tool the board drives; empty: the cutting tool if any, else the first
  double seconds = 0;               // run time; 0 = until SIGINT/SIGTERM
  double handshake_timeout = 5.0;   // s without an identity reply before giving up
  double ring_rate = 50.0;          // Hz of ring updates while in contact
  double approach = 0.006;          // m: a face this close ahead of the tool point gets its patch downloaded
  double force_report_rate = 0;     // Hz written to the board's force_report_rate register; 0: the board's own
  bool dds = false;                 // publish on Cyclone DDS (also implied by --dds-config)
  std::string dds_config;           // file with the Cyclone XML (the lab configuration)
  unsigned dds_domain = 0;          // DDS domain id (tests use their own)
  std::string summary_json;         // write the run summary there as JSON
  std::string force_log;            // CSV: every aligned board force next to the full-mesh reference
  bool progress = false;            // a status line on stderr once a second
  bool suggest_contact = false;     // print a surface point of the scene for the tool to press, then exit
  std::string contact_kind = "face";  // that point inside a face, on a node or in the middle of an edge
};

// s the host waits for the socketcand bus to accept it and answer the handshake before it gives up (exit 1).
inline constexpr int kBusConnectTimeoutS = 5;

class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Throws UsageError naming the option, the value and what was expected.
[[nodiscard]] Options parse_options(const std::vector<std::string>& args);
[[nodiscard]] std::string usage();
// --help: every option with its default and unit, and the exit codes.
[[nodiscard]] std::string help();

// Parsed socketcand URL.
struct BusAddress {
  std::string kind;  // "socketcand" or "socketcan"
  std::string host;
  unsigned port = 0;
  std::string channel;
};
// Throws UsageError for anything but a loopback socketcand URL or a socketcan interface name.
[[nodiscard]] BusAddress parse_bus(const std::string& url);

}  // namespace hapticsim::app
