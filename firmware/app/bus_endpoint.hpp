// The board's end of the CAN protocol (protocol/, generated header-only codec): decodes the host's
// frames into FirmwareApp calls and encodes the board's replies and status messages.
//
//   host -> board   heartbeat_host, time_sync_request   feed the watchdog (once decoded without error)
//                   register_read / register_write      -> register_reply (feeds the watchdog too)
//                   identity_request                    -> identity (capabilities from the build switches)
//   board -> host   heartbeat_board                     every heartbeat tick (TickOutput::heartbeat_due)
//                   fault                               when a fault bit is raised, and with each heartbeat
//                                                       while one is latched
// Only a frame that decodes without error counts as host traffic: a babbling or corrupted bus must not keep
// the watchdog alive. Multi-frame messages (patch_download, ring_update) belong to the patch store.
//
// Registers: the protocol's register table (ids, types, ranges, defaults) is the bus contract. Registers
// with a safety meaning map onto RegisterFile, so a write must pass both the protocol's range and the
// firmware's own (safety) range; the others are kept in a shadow store for the contact core.
// All work is O(1) per frame; no allocation; replies go to a caller-supplied sink.
#pragma once

#include <cstdint>

#include "app/firmware_app.hpp"
#include "protocol/spec_messages.hpp"
#include "protocol/spec_registers.hpp"
#include "protocol/transport.hpp"

namespace hapticsim::fw {

using FrameSink = void (*)(void* ctx, const protocol::Frame& f);

struct BusCounters {
  std::uint32_t rx_frames = 0;   // decoded without error
  std::uint32_t rx_errors = 0;   // failed to decode (bad length, enum, flags, unknown id)
  std::uint32_t rx_ignored = 0;  // valid ids this endpoint does not handle (multi-frame patch traffic, ...)
  std::uint32_t tx_frames = 0;
  std::uint32_t tx_dropped = 0;  // reported by the board when its Tx queue was full
};

class BusEndpoint {
 public:
  // Applies the protocol's register defaults to the app (call before boot(), while not driving).
  BusEndpoint(FirmwareApp& app, const BuildInfo& build, protocol::Profile profile);

  void on_frame(const protocol::Frame& f, FrameSink sink, void* ctx);
  // After each tick: the heartbeat and fault messages the tick made due.
  void on_tick(const TickOutput& o, FrameSink sink, void* ctx);
  void note_tx_dropped() { ++counters_.tx_dropped; }

  const BusCounters& counters() const { return counters_; }

  // Register access by protocol id, as the bus sees it (exposed for tests and the SIL harness).
  protocol::RegisterStatus read(protocol::Register id, std::uint32_t* raw) const;
  protocol::RegisterStatus write(protocol::Register id, std::uint32_t raw);

  // Firmware fault flags -> protocol fault bits (flags without a protocol bit are carried in fault.detail).
  static std::uint16_t protocol_faults(std::uint32_t firmware_flags);

 private:
  template <typename Msg>
  void emit(const Msg& m, FrameSink sink, void* ctx);

  FirmwareApp& app_;
  BuildInfo build_;
  protocol::Profile profile_;
  BusCounters counters_{};
  std::uint32_t shadow_[32]{};  // by protocol register id (ids are < 32)
  std::uint8_t transfer_id_[4]{};
  std::uint32_t last_faults_ = 0;
};

}  // namespace hapticsim::fw
