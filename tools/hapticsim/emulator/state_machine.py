"""The board's operating state machine, the same closed transition table as the firmware
(firmware/app/state_machine.hpp), so the host cannot tell the emulator from the board by behaviour.

    boot       --boot_ok--> idle              --boot_failed / fault--> fault
    idle       --arm--> ready
    ready      --contact_begin--> in_contact  --disarm--> idle   --watchdog_expired--> timeout
    in_contact --contact_end--> ready         --disarm--> idle   --watchdog_expired--> timeout
    timeout    --arm--> ready (explicit re-arm) --disarm--> idle
    fault      --clear_fault--> idle
    any state but boot and fault --fault--> fault
Every other (state, event) pair is rejected with the state unchanged and counted.
"""
from __future__ import annotations

from enum import IntEnum


class State(IntEnum):
    BOOT = 0
    IDLE = 1
    READY = 2
    IN_CONTACT = 3
    FAULT = 4
    TIMEOUT = 5


class Event(IntEnum):
    BOOT_OK = 0
    BOOT_FAILED = 1
    ARM = 2
    DISARM = 3
    CONTACT_BEGIN = 4
    CONTACT_END = 5
    WATCHDOG_EXPIRED = 6
    FAULT = 7
    CLEAR_FAULT = 8


_TABLE: dict[State, dict[Event, State]] = {
    State.BOOT: {Event.BOOT_OK: State.IDLE, Event.BOOT_FAILED: State.FAULT, Event.FAULT: State.FAULT},
    State.IDLE: {Event.ARM: State.READY, Event.FAULT: State.FAULT},
    State.READY: {Event.CONTACT_BEGIN: State.IN_CONTACT, Event.DISARM: State.IDLE,
                  Event.WATCHDOG_EXPIRED: State.TIMEOUT, Event.FAULT: State.FAULT},
    State.IN_CONTACT: {Event.CONTACT_END: State.READY, Event.DISARM: State.IDLE,
                       Event.WATCHDOG_EXPIRED: State.TIMEOUT, Event.FAULT: State.FAULT},
    State.TIMEOUT: {Event.ARM: State.READY, Event.DISARM: State.IDLE, Event.FAULT: State.FAULT},
    State.FAULT: {Event.CLEAR_FAULT: State.IDLE},
}


def next_state(s: State, e: Event) -> tuple[State, bool]:
    to = _TABLE[s].get(e)
    return (s, False) if to is None else (to, True)


def drives_outputs(s: State) -> bool:
    return s in (State.READY, State.IN_CONTACT)


class StateMachine:
    def __init__(self) -> None:
        self.state = State.BOOT
        self.rejected = 0

    def handle(self, e: Event) -> bool:
        self.state, ok = next_state(self.state, e)
        if not ok:
            self.rejected += 1
        return ok
