"""The board's operating state machine: the spec's closed transition table (protocol/spec/messages.yaml, `board`,
generated into hapticsim.protocol._spec as TRANSITIONS and DRIVING_STATES), the same table the firmware runs
(protocol/include/protocol/spec_board.hpp), so the host cannot tell the emulator from the board by behaviour.
Every (state, event) pair that is not a listed transition is rejected with the state unchanged and counted.
"""
from __future__ import annotations

from hapticsim.protocol._spec import DRIVING_STATES, TRANSITIONS
from hapticsim.protocol._spec import BoardEvent as Event
from hapticsim.protocol._spec import BoardState as State

__all__ = ["Event", "State", "StateMachine", "drives_outputs", "next_state"]


def next_state(s: State, e: Event) -> tuple[State, bool]:
    to = TRANSITIONS[s].get(e)
    return (s, False) if to is None else (to, True)


def drives_outputs(s: State) -> bool:
    return s in DRIVING_STATES


class StateMachine:
    def __init__(self) -> None:
        self.state = State.BOOT
        self.rejected = 0

    def handle(self, e: Event) -> bool:
        self.state, ok = next_state(self.state, e)
        if not ok:
            self.rejected += 1
        return ok
