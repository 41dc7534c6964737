// What a run measured, for the progress line and the final summary.
#pragma once
#include <algorithm>
#include <cstdint>
#include <string>
#include <vector>

namespace hapticsim::app {

// Samples kept in a vector reserved up front; percentile() sorts a copy (only for the summary).
class Samples {
 public:
  explicit Samples(std::size_t reserve = 1 << 16) { v_.reserve(reserve); }
  void add(double x) {
    if (v_.size() < v_.capacity()) v_.push_back(x);  // a bounded record: no reallocation in the loop
  }
  [[nodiscard]] std::size_t size() const { return v_.size(); }
  [[nodiscard]] double percentile(double p) const {
    if (v_.empty()) return 0;
    std::vector<double> s = v_;
    const auto k = static_cast<std::size_t>(p / 100.0 * static_cast<double>(s.size() - 1) + 0.5);
    std::nth_element(s.begin(), s.begin() + static_cast<std::ptrdiff_t>(k), s.end());
    return s[k];
  }
  [[nodiscard]] double max() const { return v_.empty() ? 0 : *std::max_element(v_.begin(), v_.end()); }

 private:
  std::vector<double> v_;
};

struct RunStats {
  double wall_s = 0;
  std::uint64_t frames_rx = 0, frames_tx = 0, bytes_rx = 0, bytes_tx = 0;
  double bus_time_s = 0;               // modelled bus occupancy of every frame seen or sent
  std::uint64_t tool_states = 0, patch_updates = 0, force_reports = 0, ring_updates = 0;
  std::uint64_t propagation_steps = 0, downloads = 0, handoffs = 0, cut_events = 0, contact_events = 0;
  std::uint64_t faults = 0, handshakes = 0, reconnects = 0, decode_errors = 0;
  std::uint64_t arm_commands = 0, command_refusals = 0, other_tool_states = 0, handler_errors = 0;
  std::uint64_t register_writes_ok = 0;  // technique register writes the board confirmed
  std::uint64_t reidentifications = 0;   // identities from a board already identified (reboots)
  std::uint64_t unsolicited_replies = 0;  // command replies to no command of this host
  std::uint64_t downloads_deferred = 0;   // patch downloads held back by the download rate limit
  std::uint64_t tx_deferred = 0;          // messages not sent because the transport had no room for all their frames
  std::uint64_t tx_refused_by_bus = 0;    // own frames the bus reported dropped (must stay 0 with flow control)
  double bus_busy_s = 0;                  // measured: the union of the bus time of every frame seen on the bus
  double bus_span_s = 0;                  // the time bus_busy_s was measured over (bus load = busy / span <= 1)
  std::string error;                      // why the run ended early (empty: it ran to its end or was stopped)
  // cutting: cuts started, face transitions applied, patch re-downloads after a topology change
  std::uint64_t cuts_started = 0, cut_transitions = 0, cut_downloads = 0;
  std::uint64_t cut_stops_ignored = 0;  // board cut_stops right after a download (its decision restarted)
  std::uint64_t cut_restarts_ignored = 0;  // board cut_starts right after a cut ended, on the patch sent for it
  std::size_t faces_start = 0, faces_now = 0, nodes_start = 0, nodes_now = 0;
  double cut_rebuild_s = 0;             // time spent rebuilding physics, broad phase and patch after cuts
  // The incision at the end of the run: the lips (groups of nodes that share one home position: a node and the
  // copies a cut split off it), how far each lip pair stands apart, and how far the cut's new nodes rest from the
  // undeformed surface of the uncut object.
  std::size_t cut_lips = 0;
  double cut_gap_mean_m = 0, cut_gap_max_m = 0;
  std::size_t cut_new_nodes = 0;
  double cut_off_surface_mean_m = 0, cut_off_surface_max_m = 0;
  std::uint64_t cuts_made = 0;  // cuts that left their start face (those that changed the mesh, [0113])
  double peak_patch_displacement_m = 0;  // the largest |position - home| of a board node the board streamed
  double cut_threshold_n = 0;           // the smallest cutting threshold of the cuttable objects (0: the run cannot cut)
  double peak_normal_n = 0;             // the largest normal force the board reported (N)
  std::uint32_t first_tick = 0, last_tick = 0;
  double first_tick_wall = 0, last_tick_wall = 0;
  double patch_first_wall = 0, patch_last_wall = 0;
  double prop_time_s = 0;               // time spent in propagation
  std::size_t propagation_peak_nodes = 0;   // the most nodes moving after one host step
  std::uint32_t propagation_peak_level = 0;  // the deepest level of connectedness among them
  Samples latency_ms;                   // tool sample (bus time of the patch-state frame) -> ring update sent
  Samples latency_cutting_ms;           // the same, of the samples taken while a cut is active (CutDriver::active)
  // Force error (host_session.cpp reference_step): the board's force report against the full-mesh
  // reference at the same board tick, same technique, held nodes and weights, workspace frame, N.
  Samples force_err_n;                  // |F_board - F_ref| (vectors)
  Samples force_normal_err_n;           // |F_board . n - F_ref . n| along the outward contact-face normal
  Samples force_ref_n;                  // |F_ref|
  Samples force_board_n;                // |F_board|
  std::uint64_t force_unaligned = 0;    // force reports whose tick's patch state never completed
  std::uint64_t force_skipped = 0;      // reports while cutting (scaled by the cut's give) or saturated
  Samples handoff_step_n;               // |force after - before| at each hand-off (N)
  std::string identity;
  std::string enabled;
  std::string technique;  // the driven tool's (sticky_node, shrink_face, push_face; empty without tools)
};

}  // namespace hapticsim::app
