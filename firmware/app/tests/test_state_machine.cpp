// The closed transition table (the spec's, generated into protocol/spec_board.hpp): every (state, event) pair
// checked against an expectation written out here, so a change of the board's state machine in the spec is a
// deliberate change of this safety test too.
#include <gtest/gtest.h>

#include <cstring>

#include "app/state_machine.hpp"

namespace fw = hapticsim::fw;
namespace p = hapticsim::protocol;
using fw::Event;
using fw::State;

namespace {
// The expected table, written out independently of the spec.
struct Expected {
  State from;
  Event e;
  State to;
};
constexpr Expected kAllowed[] = {
    {State::kBoot, Event::kBootOk, State::kIdle},
    {State::kBoot, Event::kBootFailed, State::kFault},
    {State::kBoot, Event::kFault, State::kFault},
    {State::kIdle, Event::kArm, State::kReady},
    {State::kIdle, Event::kFault, State::kFault},
    {State::kReady, Event::kContactBegin, State::kInContact},
    {State::kReady, Event::kDisarm, State::kIdle},
    {State::kReady, Event::kWatchdogExpired, State::kTimeout},
    {State::kReady, Event::kFault, State::kFault},
    {State::kInContact, Event::kContactEnd, State::kReady},
    {State::kInContact, Event::kDisarm, State::kIdle},
    {State::kInContact, Event::kWatchdogExpired, State::kTimeout},
    {State::kInContact, Event::kFault, State::kFault},
    {State::kTimeout, Event::kArm, State::kReady},
    {State::kTimeout, Event::kDisarm, State::kIdle},
    {State::kTimeout, Event::kFault, State::kFault},
    {State::kFault, Event::kClearFault, State::kIdle},
};
}  // namespace

TEST(StateMachine, EveryPairMatchesTheTable) {
  int accepted_total = 0;
  for (int s = 0; s < static_cast<int>(p::kBoardStateCount); ++s) {
    for (int e = 0; e < static_cast<int>(p::kBoardEventCount); ++e) {
      const State from = static_cast<State>(s);
      const Event ev = static_cast<Event>(e);
      State want = from;
      bool want_ok = false;
      for (const Expected& x : kAllowed) {
        if (x.from == from && x.e == ev) {
          want = x.to;
          want_ok = true;
        }
      }
      bool ok = !want_ok;
      const State got = fw::next_state(from, ev, &ok);
      EXPECT_EQ(got, want) << p::to_string(from) << " + " << p::to_string(ev);
      EXPECT_EQ(ok, want_ok) << p::to_string(from) << " + " << p::to_string(ev);
      accepted_total += ok ? 1 : 0;
    }
  }
  EXPECT_EQ(accepted_total, static_cast<int>(sizeof(kAllowed) / sizeof(kAllowed[0])));
}

TEST(StateMachine, OnlyReadyAndInContactDrive) {
  for (int s = 0; s < static_cast<int>(p::kBoardStateCount); ++s) {
    const State st = static_cast<State>(s);
    EXPECT_EQ(fw::drives_outputs(st), st == State::kReady || st == State::kInContact) << p::to_string(st);
  }
}

TEST(StateMachine, NoPathFromFaultToDrivingWithoutClearAndArm) {
  fw::StateMachine m;
  ASSERT_TRUE(m.handle(Event::kBootOk));
  ASSERT_TRUE(m.handle(Event::kFault));
  for (Event e : {Event::kArm, Event::kContactBegin, Event::kBootOk, Event::kContactEnd, Event::kDisarm}) {
    EXPECT_FALSE(m.handle(e));
    EXPECT_EQ(m.state(), State::kFault);
  }
  EXPECT_EQ(m.rejected_count(), 5u);
  EXPECT_TRUE(m.handle(Event::kClearFault));
  EXPECT_EQ(m.state(), State::kIdle);
  EXPECT_FALSE(fw::drives_outputs(m.state()));
}

TEST(StateMachine, NamesAreDistinct) {
  for (int a = 0; a < static_cast<int>(p::kBoardStateCount); ++a) {
    for (int b = a + 1; b < static_cast<int>(p::kBoardStateCount); ++b) {
      EXPECT_STRNE(p::to_string(static_cast<State>(a)), p::to_string(static_cast<State>(b)));
    }
  }
  for (int a = 0; a < static_cast<int>(p::kBoardEventCount); ++a) {
    EXPECT_STRNE(p::to_string(static_cast<Event>(a)), "?");
  }
}
