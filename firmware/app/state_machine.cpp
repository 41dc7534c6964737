#include "app/state_machine.hpp"

namespace hapticsim::fw {

const char* state_name(State s) {
  switch (s) {
    case State::kBoot: return "boot";
    case State::kIdle: return "idle";
    case State::kReady: return "ready";
    case State::kInContact: return "in_contact";
    case State::kFault: return "fault";
    case State::kTimeout: return "timeout";
  }
  return "?";
}

const char* event_name(Event e) {
  switch (e) {
    case Event::kBootOk: return "boot_ok";
    case Event::kBootFailed: return "boot_failed";
    case Event::kArm: return "arm";
    case Event::kDisarm: return "disarm";
    case Event::kContactBegin: return "contact_begin";
    case Event::kContactEnd: return "contact_end";
    case Event::kWatchdogExpired: return "watchdog_expired";
    case Event::kFault: return "fault";
    case Event::kClearFault: return "clear_fault";
  }
  return "?";
}

State next_state(State from, Event e, bool* accepted) {
  State to = from;
  bool ok = true;
  switch (from) {
    case State::kBoot:
      if (e == Event::kBootOk) to = State::kIdle;
      else if (e == Event::kBootFailed || e == Event::kFault) to = State::kFault;
      else ok = false;
      break;
    case State::kIdle:
      if (e == Event::kArm) to = State::kReady;
      else if (e == Event::kFault) to = State::kFault;
      else ok = false;
      break;
    case State::kReady:
      if (e == Event::kContactBegin) to = State::kInContact;
      else if (e == Event::kDisarm) to = State::kIdle;
      else if (e == Event::kWatchdogExpired) to = State::kTimeout;
      else if (e == Event::kFault) to = State::kFault;
      else ok = false;
      break;
    case State::kInContact:
      if (e == Event::kContactEnd) to = State::kReady;
      else if (e == Event::kDisarm) to = State::kIdle;
      else if (e == Event::kWatchdogExpired) to = State::kTimeout;
      else if (e == Event::kFault) to = State::kFault;
      else ok = false;
      break;
    case State::kTimeout:
      if (e == Event::kArm) to = State::kReady;
      else if (e == Event::kDisarm) to = State::kIdle;
      else if (e == Event::kFault) to = State::kFault;
      else ok = false;
      break;
    case State::kFault:
      if (e == Event::kClearFault) to = State::kIdle;
      else ok = false;
      break;
  }
  if (accepted != nullptr) *accepted = ok;
  return to;
}

bool StateMachine::handle(Event e) {
  bool ok = false;
  state_ = next_state(state_, e, &ok);
  if (!ok) ++rejected_;
  return ok;
}

}  // namespace hapticsim::fw
