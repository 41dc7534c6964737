// What a run measured, for the progress line and the final summary.
#pragma once
#include <algorithm>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace hapticsim::app {

// A figure's samples for the summary's percentiles: a fixed reservoir (Vitter's algorithm R) whose storage is
// allocated and written at construction, so a run of any length keeps the same memory (flat by design, no page
// first touched mid-run) and the percentiles describe the whole run, not only its first `capacity` samples.
// max() and size() are exact over every sample; percentile() sorts a copy (only for the summary).
class Samples {
 public:
  explicit Samples(std::size_t capacity = 1 << 16)
      : v_(capacity, std::numeric_limits<double>::quiet_NaN()) {}  // a non-zero fill really writes every page
  void add(double x) {
    max_ = seen_ == 0 ? x : std::max(max_, x);
    if (seen_ < v_.size()) {
      v_[seen_] = x;
    } else {
      const std::uint64_t j = next_random() % (seen_ + 1);  // keep x with probability capacity / (seen + 1)
      if (j < v_.size()) v_[j] = x;
    }
    ++seen_;
  }
  [[nodiscard]] std::size_t size() const { return seen_; }  // samples taken
  [[nodiscard]] std::size_t kept() const { return std::min<std::size_t>(seen_, v_.size()); }
  [[nodiscard]] double percentile(double p) const {
    const std::size_t n = kept();
    if (n == 0) return 0;
    std::vector<double> s(v_.begin(), v_.begin() + static_cast<std::ptrdiff_t>(n));
    const auto k = static_cast<std::size_t>(p / 100.0 * static_cast<double>(n - 1) + 0.5);
    std::nth_element(s.begin(), s.begin() + static_cast<std::ptrdiff_t>(k), s.end());
    return s[k];
  }
  [[nodiscard]] double max() const { return seen_ == 0 ? 0 : max_; }

 private:
  std::uint64_t next_random() {  // splitmix64: a fixed seed, so a run's summary is reproducible
    std::uint64_t z = (rng_ += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  std::vector<double> v_;
  std::size_t seen_ = 0;
  double max_ = 0;
  std::uint64_t rng_ = 0x5EED;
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
  // Why each handshake after the first happened (their sum is handshakes - 1 once the first completed): a board
  // fault (re-handshake to clear it; rehandshake_fault_bits ORs the bits), a re-identification (reboot, another
  // board), the transport reconnecting, the board silent for 1 s.
  std::uint64_t rehandshakes_fault = 0, rehandshakes_reidentified = 0, rehandshakes_reconnect = 0,
                rehandshakes_silent = 0;
  std::uint16_t rehandshake_fault_bits = 0;
  std::uint64_t identity_repeats = 0;  // the current board's identity again within 0.5 s (a duplicated frame, a
                                       // late answer to this handshake's requests): not a reboot, ignored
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
  // Stability (physics stability.hpp): the start-up decision the host runs (the scene's solver.policy applied
  // against the explicit step bound) and the run-time guard's events in the host's propagation (each rolled
  // back to the last good state before the step's positions reached the patch, the ring or the mesh).
  std::string integrator;                     // the decided one
  int substeps = 1;                           // the decided ones
  double step_bound_s = 0;                    // the explicit bound the guard checks against (+inf: implicit)
  std::uint64_t guard_non_finite = 0;         // steps with a non-finite position or velocity
  std::uint64_t guard_energy_growth = 0;      // energy checks a stable step cannot fail
  std::uint64_t guard_out_of_bounds = 0;      // steps that moved a node outside the scene's bounds
  bool guard_switched_to_implicit = false;
  std::string guard_last_event;
  std::string identity;
  std::string enabled;
  std::string technique;  // the driven tool's (sticky_node, shrink_face, push_face; empty without tools)
};

}  // namespace hapticsim::app
