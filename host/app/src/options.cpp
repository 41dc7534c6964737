#include "hapticsim/app/options.hpp"

#include <charconv>
#include <cmath>

namespace hapticsim::app {
namespace {

double number(const std::string& opt, const std::string& v, double lo, double hi) {
  double x = 0;
  const char* end = v.data() + v.size();
  const auto r = std::from_chars(v.data(), end, x);
  if (r.ec != std::errc{} || r.ptr != end || !std::isfinite(x) || x < lo || x > hi) {
    throw UsageError(opt + " '" + v + "': expected a number in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  }
  return x;
}

}  // namespace

std::string usage() {
  return "usage: hapticsim [--scene FILE] --bus socketcand://127.0.0.1:PORT/CHANNEL | socketcan://IFACE\n"
         "       [--profile fd|classic] [--tool NAME] [--seconds S] [--ring-rate HZ] [--approach M]\n"
         "       [--handshake-timeout S] [--dds] [--dds-config FILE] [--dds-domain N] [--summary-json FILE] [--force-log FILE.csv]\n"
         "       [--force-report-rate HZ] [--progress]\n"
         "       hapticsim --scene FILE --suggest-contact [--contact-kind face|node|edge]\n"
         "                 (prints x,y,z of a surface point to press: inside a face (default), on a node, mid-edge)\n";
}

std::string help() {
  return "\n"
         "The host simulator: loads a scene, connects to the actuator board over CAN and runs the session.\n"
         "  --scene FILE              scene (TOML), default host/scenes/default.toml\n"
         "  --bus URL                 socketcand://127.0.0.1:PORT/CHANNEL (loopback only) or socketcan://IFACE; required;\n"
         "                            a bus not ready within " + std::to_string(kBusConnectTimeoutS) + " s, or one refusing the channel, is exit 1\n"
         "  --profile fd|classic      CAN profile, default fd (CAN FD 1/5 Mbit/s)\n"
         "  --tool NAME               scene tool the board drives; default the cutting tool if the scene cuts, else the first\n"
         "  --seconds S               run time in s; 0 (default) until SIGINT or SIGTERM\n"
         "  --ring-rate HZ            ring updates per second while in contact, 1..1000, default 50\n"
         "  --approach M              a face this close ahead of a free tool point (m) gets its patch, 0..0.1, default 0.006\n"
         "  --handshake-timeout S     s without an identity reply before giving up, 0.1..600, default 5\n"
         "  --force-report-rate HZ    written to the board's force_report_rate register, 1..1000; default the board's\n"
         "  --dds                     publish the state on Cyclone DDS (loopback configuration)\n"
         "  --dds-config FILE         Cyclone DDS XML configuration (implies --dds), e.g. a lab network\n"
         "  --dds-domain N            DDS domain id, 0..230, default 0\n"
         "  --summary-json FILE       the run's summary as JSON, written on every exit after the session started\n"
         "  --force-log FILE.csv      every aligned board force with the full-mesh reference, tick, tool point, events\n"
         "  --progress                a status line on stderr once a second\n"
         "  --suggest-contact         print x,y,z (m) of a surface point to press and exit; --contact-kind face|node|edge\n"
         "Exit codes: 0 done (summary on stdout), 1 refused or failed at run time (the summary is still written),\n"
         "2 bad command line or bad scene (one line on stderr).\n";
}

Options parse_options(const std::vector<std::string>& args) {
  Options o;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&]() -> const std::string& {
      if (i + 1 >= args.size()) throw UsageError(a + ": expected a value after it");
      return args[++i];
    };
    if (a == "--scene") o.scene = value();
    else if (a == "--bus") o.bus = value();
    else if (a == "--profile") {
      o.profile = value();
      if (o.profile != "fd" && o.profile != "classic") throw UsageError("--profile '" + o.profile + "': expected fd or classic");
    } else if (a == "--tool") o.tool = value();
    else if (a == "--seconds") o.seconds = number(a, value(), 0, 1e6);
    else if (a == "--handshake-timeout") o.handshake_timeout = number(a, value(), 0.1, 600);
    else if (a == "--ring-rate") o.ring_rate = number(a, value(), 1, 1000);
    else if (a == "--approach") o.approach = number(a, value(), 0, 0.1);
    else if (a == "--force-report-rate") o.force_report_rate = number(a, value(), 1, 1000);
    else if (a == "--dds") o.dds = true;
    else if (a == "--dds-config") { o.dds_config = value(); o.dds = true; }
    else if (a == "--dds-domain") o.dds_domain = static_cast<unsigned>(number(a, value(), 0, 230));
    else if (a == "--summary-json") o.summary_json = value();
    else if (a == "--force-log") o.force_log = value();
    else if (a == "--progress") o.progress = true;
    else if (a == "--suggest-contact") o.suggest_contact = true;
    else if (a == "--contact-kind") {
      o.contact_kind = value();
      if (o.contact_kind != "face" && o.contact_kind != "node" && o.contact_kind != "edge") {
        throw UsageError("--contact-kind '" + o.contact_kind + "': expected face, node or edge");
      }
    }
    else throw UsageError("unknown option '" + a + "'");
  }
  if (o.bus.empty() && !o.suggest_contact) throw UsageError("--bus: required (socketcand://127.0.0.1:PORT/CHANNEL)");
  if (!o.bus.empty()) (void)parse_bus(o.bus);
  return o;
}

BusAddress parse_bus(const std::string& url) {
  BusAddress b;
  const std::string sc = "socketcand://";
  const std::string sk = "socketcan://";
  if (url.rfind(sk, 0) == 0) {
    b.kind = "socketcan";
    b.channel = url.substr(sk.size());
    if (b.channel.empty()) throw UsageError("--bus '" + url + "': expected socketcan://IFACE");
    return b;
  }
  if (url.rfind(sc, 0) != 0) throw UsageError("--bus '" + url + "': expected socketcand://HOST:PORT/CHANNEL or socketcan://IFACE");
  const std::string rest = url.substr(sc.size());
  const auto slash = rest.find('/');
  const auto colon = rest.rfind(':', slash);
  if (slash == std::string::npos || colon == std::string::npos || colon == 0) {
    throw UsageError("--bus '" + url + "': expected socketcand://HOST:PORT/CHANNEL");
  }
  b.kind = "socketcand";
  b.host = rest.substr(0, colon);
  if (b.host.size() > 2 && b.host.front() == '[' && b.host.back() == ']') b.host = b.host.substr(1, b.host.size() - 2);
  b.port = static_cast<unsigned>(number("--bus port", rest.substr(colon + 1, slash - colon - 1), 1, 65535));
  b.channel = rest.substr(slash + 1);
  if (b.channel.empty()) throw UsageError("--bus '" + url + "': the channel after the port is empty");
  // Project rule: loopback networking only.
  if (b.host != "127.0.0.1" && b.host != "::1" && b.host != "localhost") {
    throw UsageError("--bus host '" + b.host + "': only loopback (127.0.0.1 or ::1) is allowed");
  }
  if (b.host == "localhost") b.host = "127.0.0.1";
  return b;
}

}  // namespace hapticsim::app
