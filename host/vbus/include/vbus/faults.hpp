// Run-time fault injection settings of one bus channel (switched by the `vbus_fault` control command).
//
// What each fault means on the model (and on a real bus):
//  drop       the frame finishes on the bus but no node receives it (a receiver-side loss; on a real bus this
//             is a node that missed the frame, e.g. a full receive FIFO).
//  corrupt    the frame fails the receivers' CRC check: it is never delivered, an error frame follows, the
//             transmitter's TEC rises by 8 and every receiver's REC by 1 (ISO 11898-1 fault confinement). With
//             retransmit set the controller sends it again automatically, as real controllers do; without, it
//             is lost (one-shot mode) - what an application sees as "a lost frame and an error count".
//  duplicate  the transmitter sees an error in the last EOF bit after the receivers accepted the frame, so it
//             retransmits a frame everyone already has: the frame arrives twice (a genuine CAN behaviour).
//  delay      delivery is late by delay + uniform jitter; order is kept (a slow host or gateway).
//  reorder    a frame is held back and delivered after the next one. Impossible on one real bus (arbitration
//             serialises frames): this is a GATEWAY fault, a store-and-forward hop that reorders.
//  cut        a node is unplugged: what it sends never reaches the bus and it receives nothing.
//  babble     a faulty node transmits one frame back to back (or every period) at the given priority: lower
//             identifiers still win arbitration, higher ones starve.
// drop/corrupt/duplicate/delay/reorder apply to frames matching the id filter ((key & mask) == (id & mask), mask 0
// = every frame).
#pragma once

#include <cstdint>

#include "transport/can_frame.hpp"

namespace hapticsim::vbus {

struct IdFilter {
  std::uint32_t id = 0;
  std::uint32_t mask = 0;  // 0: every frame
  [[nodiscard]] constexpr bool matches(std::uint32_t frame_id) const noexcept {
    return (frame_id & mask) == (id & mask);
  }
};

struct Babble {
  bool on = false;
  transport::CanFrame frame{};
  std::int64_t period_ns = 0;  // 0: back to back, whenever it can win the bus
};

struct FaultSet {
  double drop_p = 0.0;
  double corrupt_p = 0.0;
  bool corrupt_retransmit = false;
  double duplicate_p = 0.0;
  std::int64_t delay_ns = 0;
  std::int64_t jitter_ns = 0;
  double reorder_p = 0.0;
  std::int64_t reorder_hold_ns = 20'000'000;  // a held frame goes out after this even if no other frame comes
  IdFilter filter{};
  Babble babble{};
};

}  // namespace hapticsim::vbus
