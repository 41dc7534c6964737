#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "hapticsim/app/host_session.hpp"

namespace hapticsim::app {
namespace {

std::string json_escape(const std::string& in) {
  std::string out;
  for (const char c : in) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      out += ' ';
    } else {
      out += c;
    }
  }
  return out;
}

// The measured busy fraction of the bus (never above 1: a union of frame times over the span it covers).
double bus_load(const RunStats& s) { return s.bus_span_s > 0 ? std::clamp(s.bus_busy_s / s.bus_span_s, 0.0, 1.0) : 0.0; }

// A number for JSON: null where it is not finite (an implicit run has no explicit bound).
std::string json_number(double v) {
  if (!std::isfinite(v)) return "null";
  std::ostringstream o;
  o.precision(17);
  o << v;
  return o.str();
}

std::uint64_t guard_events(const RunStats& s) { return s.guard_non_finite + s.guard_energy_growth + s.guard_out_of_bounds; }

// The start-up decision and what the run-time guard caught (or that it caught nothing: the run stayed stable).
std::string stability_line(const RunStats& s) {
  char b[512];
  std::snprintf(b, sizeof b, "stability: %s, %d substep(s), explicit step bound %s; ", s.integrator.c_str(), s.substeps,
                std::isfinite(s.step_bound_s) ? (std::to_string(s.step_bound_s) + " s").c_str() : "none (implicit)");
  std::string line = b;
  if (guard_events(s) == 0) return line + "run-time guard: no event (no step blew up)";
  std::snprintf(b, sizeof b,
                "UNSTABLE: run-time guard caught %llu blown-up step(s) (%llu non-finite, %llu energy growth, %llu outside the "
                "scene's bounds), each rolled back to the last good state before any patch or ring used it%s; last: ",
                static_cast<unsigned long long>(guard_events(s)), static_cast<unsigned long long>(s.guard_non_finite),
                static_cast<unsigned long long>(s.guard_energy_growth), static_cast<unsigned long long>(s.guard_out_of_bounds),
                s.guard_switched_to_implicit ? ", then switched to implicit_euler" : "");
  return line + b + s.guard_last_event;
}

}  // namespace

std::string summary_text(const RunStats& s) {
  std::ostringstream o;
  const double w = std::max(s.wall_s, 1e-9);
  const double loop = s.last_tick_wall > s.first_tick_wall ? static_cast<double>(s.last_tick - s.first_tick) / (s.last_tick_wall - s.first_tick_wall) : 0;
  const double stream = s.patch_last_wall > s.patch_first_wall ? static_cast<double>(s.patch_updates - 1) / (s.patch_last_wall - s.patch_first_wall) : 0;
  char b[4096];
  std::snprintf(b, sizeof b,
                "run: %.1f s, device: %s\n"
                "enabled: %s\n"
                "rates: board loop %.0f Hz (tool-sample ticks), state stream %.0f Hz, host propagation %.0f steps/s (%.1f us/step, "
                "at most %zu nodes moving, to level %u)\n"
                "latency tool sample -> ring update: p50 %.2f ms, p99 %.2f ms (%zu samples)\n"
                "latency tool sample -> ring update while cutting: p50 %.2f ms, p99 %.2f ms (%zu samples)\n"
                "bus load: %.1f %% (measured: the union of the bus time of the frames on the bus over %.1f s; %llu rx + %llu tx frames)\n"
                "force error |F_board - F_ref|: p50 %.4f N, p99 %.4f N; normal component p50 %.4f N, p99 %.4f N "
                "(|F_ref| p50 %.4f N, |F_board| p50 %.4f N; %zu samples, %llu while cutting/saturated and %llu unaligned left out)\n"
                "  F_ref: the whole mesh with only the board technique's held nodes at their streamed positions (same\n"
                "  nodes, weights and tool point, same board tick, workspace frame, elastic spring force, no safety stage)\n"
                "patches: %llu downloads, %llu hand-offs (force step p50 %.4f N, max %.4f N), contact events %llu\n"
                "cuts: %llu cut events, %llu cut(s) made (%llu started), %llu face transitions applied, faces %zu -> %zu, nodes %zu -> %zu, "
                "%llu patch re-downloads after cuts (%.1f ms rebuilding), %llu board cut stops right after a download and %llu "
                "cut starts right after a cut's end ignored\n"
                "faults %llu, handshakes %llu, arm commands %llu (%llu refused), reconnects %llu, decode errors %llu, "
                "handler errors %llu, "
                "second-tool samples %llu (not driven)\n"
                "link: %llu re-identifications, %llu unsolicited replies, %llu downloads deferred by the rate limit, %llu messages "
                "deferred for transmit room, %llu frames the bus dropped%s%s\n",
                s.wall_s, s.identity.c_str(), s.enabled.c_str(), loop, stream, static_cast<double>(s.propagation_steps) / w,
                s.propagation_steps ? s.prop_time_s / static_cast<double>(s.propagation_steps) * 1e6 : 0.0,
                s.propagation_peak_nodes, static_cast<unsigned>(s.propagation_peak_level), s.latency_ms.percentile(50), s.latency_ms.percentile(99), s.latency_ms.size(),
                s.latency_cutting_ms.percentile(50), s.latency_cutting_ms.percentile(99), s.latency_cutting_ms.size(), 100.0 * bus_load(s), s.bus_span_s,
                static_cast<unsigned long long>(s.frames_rx), static_cast<unsigned long long>(s.frames_tx),
                s.force_err_n.percentile(50), s.force_err_n.percentile(99), s.force_normal_err_n.percentile(50),
                s.force_normal_err_n.percentile(99), s.force_ref_n.percentile(50), s.force_board_n.percentile(50),
                s.force_err_n.size(), static_cast<unsigned long long>(s.force_skipped),
                static_cast<unsigned long long>(s.force_unaligned), static_cast<unsigned long long>(s.downloads),
                static_cast<unsigned long long>(s.handoffs), s.handoff_step_n.percentile(50), s.handoff_step_n.max(),
                static_cast<unsigned long long>(s.contact_events), static_cast<unsigned long long>(s.cut_events),
                static_cast<unsigned long long>(s.cuts_made), static_cast<unsigned long long>(s.cuts_started),
                static_cast<unsigned long long>(s.cut_transitions), s.faces_start, s.faces_now, s.nodes_start, s.nodes_now, static_cast<unsigned long long>(s.cut_downloads),
                s.cut_rebuild_s * 1e3, static_cast<unsigned long long>(s.cut_stops_ignored),
                static_cast<unsigned long long>(s.cut_restarts_ignored), static_cast<unsigned long long>(s.faults),
                static_cast<unsigned long long>(s.handshakes), static_cast<unsigned long long>(s.arm_commands),
                static_cast<unsigned long long>(s.command_refusals), static_cast<unsigned long long>(s.reconnects),
                static_cast<unsigned long long>(s.decode_errors), static_cast<unsigned long long>(s.handler_errors),
                static_cast<unsigned long long>(s.other_tool_states),
                static_cast<unsigned long long>(s.reidentifications), static_cast<unsigned long long>(s.unsolicited_replies),
                static_cast<unsigned long long>(s.downloads_deferred), static_cast<unsigned long long>(s.tx_deferred),
                static_cast<unsigned long long>(s.tx_refused_by_bus), s.error.empty() ? "" : "; ended early: ",
                s.error.c_str());
  o << b;
  std::snprintf(b, sizeof b, "handshakes after the first: %llu after board faults (bits 0x%04X), %llu re-identifications, %llu reconnects, %llu silent board; %llu repeated identities ignored\n",
                static_cast<unsigned long long>(s.rehandshakes_fault), static_cast<unsigned>(s.rehandshake_fault_bits), static_cast<unsigned long long>(s.rehandshakes_reidentified),
                static_cast<unsigned long long>(s.rehandshakes_reconnect), static_cast<unsigned long long>(s.rehandshakes_silent), static_cast<unsigned long long>(s.identity_repeats));
  o << b;
  o << stability_line(s) << "\n";
  if (s.cut_new_nodes > 0) {
    std::snprintf(b, sizeof b,
                  "incision at the end: %zu lip pairs, gap mean %.2f mm, max %.2f mm; %zu new nodes rest %.3f mm "
                  "(mean), %.3f mm (max) off the undeformed surface\n",
                  s.cut_lips, s.cut_gap_mean_m * 1e3, s.cut_gap_max_m * 1e3, s.cut_new_nodes,
                  s.cut_off_surface_mean_m * 1e3, s.cut_off_surface_max_m * 1e3);
    o << b;
  }
  if (s.cut_threshold_n > 0 && s.cuts_started == 0) {
    std::snprintf(b, sizeof b,
                  "warning: the run could cut but never did: peak normal force %.3f N against the cutting threshold "
                  "%.3f N ([0112]; press deeper, or lower material.cut_force_threshold)\n",
                  s.peak_normal_n, s.cut_threshold_n);
    o << b;
  }
  return o.str();
}

std::string summary_json(const RunStats& s) {
  const double w = std::max(s.wall_s, 1e-9);
  const double loop = s.last_tick_wall > s.first_tick_wall ? static_cast<double>(s.last_tick - s.first_tick) / (s.last_tick_wall - s.first_tick_wall) : 0;
  const double stream = s.patch_last_wall > s.patch_first_wall ? static_cast<double>(s.patch_updates - 1) / (s.patch_last_wall - s.patch_first_wall) : 0;
  std::ostringstream o;
  o << "{\"wall_s\": " << s.wall_s << ", \"technique\": \"" << json_escape(s.technique) << "\"" << ", \"board_loop_hz\": " << loop << ", \"state_stream_hz\": " << stream
    << ", \"propagation_hz\": " << static_cast<double>(s.propagation_steps) / w
    << ", \"latency_p50_ms\": " << s.latency_ms.percentile(50) << ", \"latency_p99_ms\": " << s.latency_ms.percentile(99)
    << ", \"latency_samples\": " << s.latency_ms.size()
    << ", \"latency_cutting_p50_ms\": " << s.latency_cutting_ms.percentile(50)
    << ", \"latency_cutting_p99_ms\": " << s.latency_cutting_ms.percentile(99)
    << ", \"latency_cutting_samples\": " << s.latency_cutting_ms.size() << ", \"bus_load\": " << bus_load(s)
    << ", \"force_error_p50_n\": " << s.force_err_n.percentile(50) << ", \"force_error_p99_n\": " << s.force_err_n.percentile(99)
    << ", \"force_reference_p50_n\": " << s.force_ref_n.percentile(50) << ", \"force_samples\": " << s.force_err_n.size()
    << ", \"force_board_p50_n\": " << s.force_board_n.percentile(50)
    << ", \"force_normal_error_p50_n\": " << s.force_normal_err_n.percentile(50)
    << ", \"force_normal_error_p99_n\": " << s.force_normal_err_n.percentile(99)
    << ", \"force_skipped\": " << s.force_skipped << ", \"force_unaligned\": " << s.force_unaligned
    << ", \"cut_threshold_n\": " << s.cut_threshold_n << ", \"peak_normal_n\": " << s.peak_normal_n
    << ", \"cuts_started\": " << s.cuts_started << ", \"cut_transitions\": " << s.cut_transitions
    << ", \"cut_downloads\": " << s.cut_downloads << ", \"cut_lips\": " << s.cut_lips
    << ", \"cut_gap_mean_m\": " << s.cut_gap_mean_m << ", \"cut_gap_max_m\": " << s.cut_gap_max_m
    << ", \"cuts_made\": " << s.cuts_made << ", \"peak_patch_displacement_m\": " << s.peak_patch_displacement_m << ", \"cut_new_nodes\": " << s.cut_new_nodes << ", \"cut_off_surface_mean_m\": " << s.cut_off_surface_mean_m
    << ", \"cut_off_surface_max_m\": " << s.cut_off_surface_max_m << ", \"faces_start\": " << s.faces_start
    << ", \"faces_end\": " << s.faces_now << ", \"nodes_start\": " << s.nodes_start << ", \"nodes_end\": " << s.nodes_now
    << ", \"handler_errors\": " << s.handler_errors << ", \"arm_commands\": " << s.arm_commands << ", \"command_refusals\": " << s.command_refusals
    << ", \"downloads\": " << s.downloads << ", \"handoffs\": " << s.handoffs
    << ", \"handoff_step_max_n\": " << s.handoff_step_n.max() << ", \"tool_states\": " << s.tool_states
    << ", \"patch_updates\": " << s.patch_updates << ", \"ring_updates\": " << s.ring_updates
    << ", \"propagation_steps\": " << s.propagation_steps << ", \"propagation_peak_nodes\": " << s.propagation_peak_nodes
    << ", \"propagation_peak_level\": " << s.propagation_peak_level << ", \"cut_events\": " << s.cut_events
    << ", \"contact_events\": " << s.contact_events << ", \"faults\": " << s.faults << ", \"handshakes\": " << s.handshakes
    << ", \"reconnects\": " << s.reconnects << ", \"decode_errors\": " << s.decode_errors
    << ", \"frames_rx\": " << s.frames_rx << ", \"frames_tx\": " << s.frames_tx
    << ", \"reidentifications\": " << s.reidentifications << ", \"unsolicited_replies\": " << s.unsolicited_replies
    << ", \"rehandshakes_fault\": " << s.rehandshakes_fault << ", \"rehandshake_fault_bits\": " << s.rehandshake_fault_bits << ", \"rehandshakes_reidentified\": " << s.rehandshakes_reidentified
    << ", \"rehandshakes_reconnect\": " << s.rehandshakes_reconnect << ", \"rehandshakes_silent\": " << s.rehandshakes_silent << ", \"identity_repeats\": " << s.identity_repeats
    << ", \"downloads_deferred\": " << s.downloads_deferred << ", \"tx_deferred\": " << s.tx_deferred
    << ", \"tx_refused_by_bus\": " << s.tx_refused_by_bus << ", \"integrator\": \"" << json_escape(s.integrator)
    << "\", \"substeps\": " << s.substeps << ", \"step_bound_s\": " << json_number(s.step_bound_s)
    << ", \"guard_events\": " << guard_events(s) << ", \"guard_non_finite\": " << s.guard_non_finite
    << ", \"guard_energy_growth\": " << s.guard_energy_growth << ", \"guard_out_of_bounds\": " << s.guard_out_of_bounds
    << ", \"guard_switched_to_implicit\": " << (s.guard_switched_to_implicit ? "true" : "false")
    << ", \"guard_last_event\": \"" << json_escape(s.guard_last_event) << "\"" << ", \"error\": \"" << json_escape(s.error) << "\"}";
  return o.str();
}

}  // namespace hapticsim::app
