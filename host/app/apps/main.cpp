// hapticsim: the host simulator. Loads a scene, connects to the actuator board over CAN (the virtual
// bus or SocketCAN), checks its capabilities and runs the session (host_session.hpp). Exit codes:
// 0 done, 1 refused or failed at run time (message on stderr), 2 bad command line or bad scene.
#include <algorithm>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>

#include "hapticsim/app/scene_contact.hpp"
#include "hapticsim/app/host_session.hpp"
#include "hapticsim/dds/state_publisher.hpp"
#include "hapticsim/mesh/scene.hpp"
#include "protocol/spec_messages.hpp"
#include "protocol/transport.hpp"
#include "transport/socketcan.hpp"
#include "transport/socketcand_client.hpp"

namespace {
std::atomic<bool> g_stop{false};
extern "C" void on_signal(int) { g_stop.store(true); }
}  // namespace

int main(int argc, char** argv) {
  using namespace hapticsim;
  app::Options opt;
  const std::vector<std::string> args(argv + 1, argv + argc);
  for (const auto& a : args) {
    if (a == "--help" || a == "-h") {
      std::cout << app::usage() << app::help();
      return 0;
    }
  }
  try {
    opt = app::parse_options(args);
  } catch (const app::UsageError& e) {
    std::cerr << "hapticsim: " << e.what() << " (see --help)\n";
    return 2;
  }
  mesh::Scene scene;
  try {
    scene = mesh::load_scene(opt.scene);
  } catch (const std::exception& e) {
    std::cerr << "hapticsim: scene: " << e.what() << "\n";
    return 2;
  }
  try {
    (void)app::requirements_of(scene, opt.tool);  // a --tool the scene lacks is a bad command line
  } catch (const std::invalid_argument& e) {
    std::cerr << "hapticsim: " << e.what() << "\n";
    return 2;
  }
  if (opt.suggest_contact) {
    const auto kind = opt.contact_kind == "node"   ? app::ContactKind::kNode
                      : opt.contact_kind == "edge" ? app::ContactKind::kEdge
                                                   : app::ContactKind::kFace;
    // The scene's own contact point (placed on its surface at load) where it has one, for the face kind.
    const auto p = scene.contact_point && kind == app::ContactKind::kFace ? *scene.contact_point : app::suggest_contact_point(scene, kind);
    std::printf("%.6f,%.6f,%.6f\n", p.x, p.y, p.z);
    return 0;
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  std::unique_ptr<transport::Transport> bus;
  const app::BusAddress addr = app::parse_bus(opt.bus);
  if (addr.kind == "socketcand") {
    transport::SocketcandConfig cfg;
    cfg.host = addr.host;
    cfg.port = static_cast<std::uint16_t>(addr.port);
    cfg.channel = addr.channel;
    // Flow control: at most this many own frames in flight, a quarter of the virtual bus's default node queue of
    // 1024 frames, or more where the profile's largest message (a full patch_download: about 630 classic frames)
    // needs it: a message goes out whole or not at all, so one larger than the window could never be sent.
    const auto prof = opt.profile == "fd" ? protocol::Profile::kFd : protocol::Profile::kClassic;
    const std::size_t per = protocol::frame_capacity(prof) - protocol::kMultiFrameHeader;
    const std::size_t largest = (protocol::kMultiFrameStartExtra + protocol::max_payload_size(protocol::PatchDownload::kId) +
                                 protocol::kMultiFrameCrc + per - 1) / per;
    cfg.confirm_window = std::max<std::size_t>(256, largest + 64);
    auto c = std::make_unique<transport::SocketcandClient>(cfg);
    if (!c->wait_ready(std::chrono::seconds(app::kBusConnectTimeoutS))) {
      if (c->refused()) {
        std::cerr << "hapticsim: --bus " << opt.bus << ": the bus refused: " << c->last_error() << "\n";
      } else {
        std::cerr << "hapticsim: --bus " << opt.bus << ": no virtual bus ready within " << app::kBusConnectTimeoutS
                  << " s (" << (c->last_error().empty() ? "no answer" : c->last_error()) << ")\n";
      }
      return 1;
    }
    bus = std::move(c);
  } else {
    transport::SocketCanConfig cfg;
    cfg.interface = addr.channel;
    cfg.fd_frames = opt.profile == "fd";
    bus = std::make_unique<transport::SocketCan>(cfg);
  }
  std::unique_ptr<dds::StatePublisher> pub;
  if (opt.dds) {
    dds::PublisherOptions po;
    po.domain_id = opt.dds_domain;
    if (!opt.dds_config.empty()) {
      std::ifstream f(opt.dds_config);
      if (!f) {
        std::cerr << "hapticsim: --dds-config " << opt.dds_config << ": cannot read the file\n";
        return 2;
      }
      po.config = "file://" + opt.dds_config;
    }
    po.events = scene.has_feature("contact") || scene.has_feature("cutting") || !scene.tools.empty();
    std::string err;
    pub = dds::StatePublisher::create(po, &err);
    if (!pub) {
      std::cerr << "hapticsim: DDS: " << err << "\n";
      return 1;
    }
  }
  try {
    app::HostSession session(std::move(scene), opt, *bus, pub.get());
    std::cerr << "hapticsim: scene " << opt.scene << ": enabled: " << session.enabled() << "\n";
    const app::RunStats st = session.run(g_stop);
    if (!st.error.empty()) std::cerr << "hapticsim: " << st.error << "\n";
    std::cout << app::summary_text(st) << std::flush;
    if (!opt.summary_json.empty()) {
      std::ofstream j(opt.summary_json);
      j << app::summary_json(st) << "\n";
      if (!j) {
        std::cerr << "hapticsim: --summary-json " << opt.summary_json << ": cannot write\n";
        return 1;
      }
    }
    if (!st.error.empty()) return 1;
  } catch (const std::exception& e) {
    std::cerr << "hapticsim: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
