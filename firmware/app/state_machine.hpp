// The board's operating state machine. The states, events and the closed transition table are the protocol's
// (protocol/spec/messages.yaml, `board`; generated into protocol/spec_board.hpp): every (state, event) pair is
// either a listed transition or rejected with the state unchanged, so no event moves the board into a driving
// state by a path nobody wrote down. The emulator runs the same generated table.
// Outputs are driven only in the spec's driving states (ready, in_contact); timeout ramps them down, fault cuts
// them at once.
#pragma once

#include <cstdint>

#include "protocol/spec_board.hpp"

namespace hapticsim::fw {

using State = protocol::BoardState;
using Event = protocol::BoardEvent;
using protocol::drives_outputs;
using protocol::next_state;

class StateMachine {
 public:
  State state() const { return state_; }
  // Applies the event; returns whether it was a transition. Rejections are counted (diagnostics).
  bool handle(Event e) {
    bool ok = false;
    state_ = next_state(state_, e, &ok);
    if (!ok) ++rejected_;
    return ok;
  }
  std::uint32_t rejected_count() const { return rejected_; }

 private:
  State state_ = State::kBoot;
  std::uint32_t rejected_ = 0;
};

}  // namespace hapticsim::fw
