// The host side of one run: the board link (handshake, capability check, heartbeat, arm; board_link.hpp), the
// whole mesh's physics (method 300, Fig. 6; mesh_physics.hpp), method 500 while the tool is free
// (scene_contact.hpp), the board's patch with its downloads, hand-offs, state stream and ring updates
// (patch_manager.hpp), cuts (cut_driver.hpp), the force error against a full-mesh reference
// (force_error_meter.hpp) and the DDS state (state_feed.hpp), wired by the board's messages.
//
// Single-threaded and poll driven: every wait is Transport::poll, so a stop request (a flag set by a
// signal handler) ends the run within one poll period. Per-step work is O(patch + active nodes); the
// only allocations after start-up are patch rebuilds (small vectors reused) and DDS serialisation.
#pragma once
#include <atomic>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "hapticsim/app/capabilities.hpp"
#include "hapticsim/app/options.hpp"
#include "hapticsim/app/run_stats.hpp"
#include "hapticsim/app/session_error.hpp"
#include "hapticsim/mesh/scene.hpp"
#include "transport/transport.hpp"

namespace hapticsim::dds {
class StatePublisher;
}

namespace hapticsim::app {

class HostSession {
 public:
  // Builds the physics of every object (throws SessionError naming the scene and the problem).
  HostSession(mesh::Scene scene, Options options, transport::Transport& bus, dds::StatePublisher* dds);
  ~HostSession();
  HostSession(const HostSession&) = delete;
  HostSession& operator=(const HostSession&) = delete;

  // Runs until `stop` is set or options.seconds pass, or until the run cannot go on (the handshake timed out,
  // the run's first board lacks a feature the scene needs): then RunStats::error says why. Returns the
  // measurements in every case.
  RunStats run(const std::atomic<bool>& stop);

  // What the scene makes the host build ("contact search, propagation, ..."); logged at start.
  [[nodiscard]] const std::string& enabled() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The summary as text (one table) and as JSON (for the demo orchestrator).
[[nodiscard]] std::string summary_text(const RunStats& s);
[[nodiscard]] std::string summary_json(const RunStats& s);

}  // namespace hapticsim::app
