// The board's end of the CAN protocol (protocol/, generated header-only codec): decodes the host's
// frames into FirmwareApp calls and encodes the board's replies and status messages. It is meant to be
// indistinguishable from the Python emulator (tools/hapticsim/emulator/device.py) except by its identity.
//
//   host -> board   heartbeat_host       feeds the watchdog; `running` arms a clean idle board, paused/stopping disarm
//                   command              arm / disarm / clear_fault / step -> command_reply (step: after the ticks)
//                   time_sync_request    -> time_sync_reply (board tick when it arrived)
//                   register_read/write  -> register_reply
//                   patch_download       multi-frame; validated into the engine's back buffer, swapped at the next
//                                        tick; a bad patch -> fault patch_invalid with the element index in detail
//                   ring_update          ring node positions of the running patch; a ring_update out of spec
//                                        (shift > 12, reserved bits or -128 delta, beyond the ring capacity) is
//                                        rejected by the decoder and never moves a node
//                   identity_request     -> identity; clears latched faults like clear_fault (never the watchdog
//                                        latch) and does NOT feed the watchdog: a host that only handshakes is
//                                        not driving the board
//   board -> host   heartbeat_board, fault, contact_event, cut_event, tool_state, force_report, patch_state
// Every decoder checks every field against the spec (protocol/README.md, wire rules): a frame out of spec is
// counted in rx_errors (and rx_out_of_spec) and dropped whole, so the board keeps its last good patch and ring.
// Only a message that decodes without error feeds the watchdog (a babbling or corrupted bus must not keep it
// alive); only `command arm` re-arms it after an expiry.
//
// Registers: the app's RegisterFile holds the protocol's register table (ids, types, ranges, defaults, writable
// states, features); a read or write is answered with its status as it is. Accepted writes of the engine's
// registers (technique, stiffness_gain) are applied to the engine at once, the others at the next tick boundary.
// Work per frame: O(frame) plus O(patch) for a completed patch_download; no allocation; replies go to a
// caller-supplied sink. Memory: one decoded PatchDownload (~4 KiB) and the reassembler's slots.
#pragma once

#include <cstdint>
#include <span>

#include "app/firmware_app.hpp"
#include "app/patch_contact_engine.hpp"
#include "protocol/reassembler.hpp"
#include "protocol/spec_messages.hpp"
#include "protocol/spec_board.hpp"
#include "protocol/spec_registers.hpp"
#include "protocol/transport.hpp"

namespace hapticsim::fw {

using FrameSink = void (*)(void* ctx, const protocol::Frame& f);

struct BusCounters {
  std::uint32_t rx_frames = 0;   // decoded without error
  std::uint32_t rx_errors = 0;   // failed to decode (bad length, enum, flags, unknown id, out of spec)
  std::uint32_t rx_out_of_spec = 0;  // of rx_errors: a field outside its spec `valid` rule (out_of_range); the
                                     // frame was not applied (heartbeat_board reports them in rx_errors)
  std::uint32_t rx_ignored = 0;  // valid ids this endpoint does not handle (multi-frame patch traffic, ...)
  std::uint32_t tx_frames = 0;
  std::uint32_t tx_dropped = 0;  // reported by the board when its Tx queue was full
};

class BusEndpoint {
 public:
  // `engine` (may be null: no patch support) is the engine the app runs; it gets the technique and stiffness gain
  // of the app's registers.
  BusEndpoint(FirmwareApp& app, const BuildInfo& build, protocol::Profile profile,
              PatchContactEngine* engine = nullptr);

  // Lock-step board: time advances only by `command step` (the board calls run_tick while steps_pending()). A
  // real-time board answers step with `unsupported`.
  void set_lockstep(bool on) { lockstep_ = on; }
  bool lockstep() const { return lockstep_; }
  std::uint32_t steps_pending() const { return steps_remaining_; }

  void on_frame(const protocol::Frame& f, FrameSink sink, void* ctx);
  // After each tick: the heartbeat and fault messages the tick made due; `tool` is the tool state the tick ran on
  // (streamed as tool_state).
  void on_tick(const TickOutput& o, const ToolState& tool, FrameSink sink, void* ctx);
  void note_tx_dropped() { ++counters_.tx_dropped; }

  const BusCounters& counters() const { return counters_; }

  // Register access by protocol id, as the bus sees it (exposed for tests and the SIL harness).
  protocol::RegisterStatus read(protocol::Register id, std::uint32_t* raw) const;
  protocol::RegisterStatus write(protocol::Register id, std::uint32_t raw);

 private:
  template <typename Msg>
  void emit(const Msg& m, FrameSink sink, void* ctx);
  void dispatch(std::uint16_t id, std::span<const std::uint8_t> in, FrameSink sink, void* ctx);
  void on_command(const protocol::Command& m, FrameSink sink, void* ctx);
  void on_patch(FrameSink sink, void* ctx);
  void on_ring(const protocol::RingUpdate& m, FrameSink sink, void* ctx);
  void on_heartbeat(const protocol::HeartbeatHost& m);
  void patch_fault(int detail, FrameSink sink, void* ctx);
  void streams(const TickOutput& o, const ToolState& tool, FrameSink sink, void* ctx);
  void patch_state(FrameSink sink, void* ctx);
  bool due(std::uint32_t rate_hz, std::uint32_t phase) const;
  void apply_engine_config();

  FirmwareApp& app_;
  BuildInfo build_;
  protocol::Profile profile_;
  BusCounters counters_{};
  std::uint8_t transfer_id_[4]{};
  FaultBits last_faults_ = 0;
  PatchContactEngine* engine_ = nullptr;
  protocol::Reassembler<2, protocol::PatchDownload::kMaxSize> reasm_;
  protocol::PatchDownload download_{};
  bool lockstep_ = false;
  std::uint32_t steps_remaining_ = 0;
  bool step_reply_pending_ = false;
  std::uint8_t step_seq_ = 0;
  std::uint8_t patch_seq_ = 0;
  std::uint32_t patch_updates_ = 0;
};

}  // namespace hapticsim::fw
