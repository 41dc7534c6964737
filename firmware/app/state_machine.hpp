// The board's operating state (issue 9 item 1): boot, idle, ready, in contact, fault, timeout.
// A closed transition table: every (state, event) pair is either a listed transition or rejected with the
// state unchanged, so no event can move the board into a driving state by a path nobody wrote down.
//
//   boot      --boot_ok--> idle            --boot_failed / fault--> fault
//   idle      --arm--> ready
//   ready     --contact_begin--> in_contact   --disarm--> idle   --watchdog_expired--> timeout
//   in_contact--contact_end--> ready          --disarm--> idle   --watchdog_expired--> timeout
//   timeout   --arm--> ready (explicit re-arm)--disarm--> idle
//   fault     --clear_fault--> idle (only when the caller has checked the cause is gone)
//   any state but boot and fault --fault--> fault
// Outputs are driven only in ready and in_contact; timeout ramps them down, fault cuts them at once.
#pragma once

#include <cstdint>

namespace hapticsim::fw {

enum class State : std::uint8_t { kBoot = 0, kIdle = 1, kReady = 2, kInContact = 3, kFault = 4, kTimeout = 5 };
inline constexpr int kStateCount = 6;

enum class Event : std::uint8_t {
  kBootOk = 0,
  kBootFailed,
  kArm,
  kDisarm,
  kContactBegin,
  kContactEnd,
  kWatchdogExpired,
  kFault,
  kClearFault,
};
inline constexpr int kEventCount = 9;

const char* state_name(State s);
const char* event_name(Event e);

// The transition table itself: the next state, or `from` with *accepted = false when the pair is not a
// transition. Pure, so tests can walk all pairs.
State next_state(State from, Event e, bool* accepted);

inline bool drives_outputs(State s) { return s == State::kReady || s == State::kInContact; }

class StateMachine {
 public:
  State state() const { return state_; }
  // Applies the event; returns whether it was a transition. Rejections are counted (diagnostics).
  bool handle(Event e);
  std::uint32_t rejected_count() const { return rejected_; }

 private:
  State state_ = State::kBoot;
  std::uint32_t rejected_ = 0;
};

}  // namespace hapticsim::fw
