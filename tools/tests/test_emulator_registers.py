"""The emulated board's register behaviour for every register of the spec (hapticsim.protocol._spec.REGISTER_SPECS,
generated from protocol/spec/messages.yaml): the default on read, writes at and beyond the range, writes in every
board state, the features a register or a value needs, and the order of the checks, all through register_read /
register_write messages. Driven from the table like firmware/app/tests/test_registers.cpp, so both boards are held
to the same spec rows."""
from __future__ import annotations

import math

import pytest

from hapticsim.emulator.device import BUILT_IN, Device, DeviceConfig
from hapticsim.emulator.registers import f32_bits, nearest_f32
from hapticsim.protocol import _spec as P

S = P.RegisterStatus
SPECS = list(P.REGISTER_SPECS.values())
EVERYTHING = int(BUILT_IN)


def make(features: int = EVERYTHING) -> Device:
    return Device(DeviceConfig(loop_rate_hz=1000, features=features))


def reply(dev: Device) -> P.RegisterReply:
    out = [m for m in dev.take_outbox() if isinstance(m, P.RegisterReply)]
    assert len(out) == 1, out
    return out[0]


def read(dev: Device, rid: int) -> P.RegisterReply:
    dev.receive(P.RegisterRead(reg=rid, seq=3))
    return reply(dev)


def write(dev: Device, rid: int, raw: int, state: P.BoardState | None = None) -> P.RegisterReply:
    if state is not None:
        dev.sm.state = state  # the rule under test is the register's; how the board got there is not
    dev.receive(P.RegisterWrite(reg=rid, seq=4, value=raw & 0xFFFFFFFF))
    return reply(dev)


def raw_of(d: P.RegisterSpec, x: float) -> int:
    return f32_bits(x) if d.type == "f32" else int(x)


def f32_step(x: float, direction: int) -> int:
    """Bit pattern of the float32 next to x (float32 x) towards the sign of `direction`."""
    b = f32_bits(x)
    if x == 0.0:
        return 0x00000001 if direction > 0 else 0x80000001
    return b + direction if x > 0.0 else b - direction


def writable_state(d: P.RegisterSpec) -> P.BoardState:
    return min(d.writable_in) if d.writable_in else P.BoardState.IDLE


def supported(d: P.RegisterSpec, features: int = EVERYTHING) -> bool:
    return not int(d.feature) & ~features


@pytest.mark.parametrize("d", SPECS, ids=lambda d: d.name)
def test_every_register_reads_its_spec_default(d: P.RegisterSpec) -> None:
    dev = make()
    r = read(dev, d.id)
    if not supported(d):
        assert r.status == S.UNSUPPORTED_FEATURE
        return
    assert r.status == S.OK
    if d.name == "loop_rate":
        assert r.value == 1000
    else:
        assert r.value == raw_of(d, d.default)


@pytest.mark.parametrize("d", [d for d in SPECS if d.writable], ids=lambda d: d.name)
def test_every_writable_register_takes_its_bounds_and_refuses_beyond(d: P.RegisterSpec) -> None:
    dev = make()
    st = writable_state(d)
    values = [d.min, d.max, d.default]
    if d.values == "feature_bits":
        values = [0, EVERYTHING, d.default]  # the bounds of the register; a board has the bits it has
    if d.values == "technique":
        values = [t for t in P.Technique if int(P.FeatureBits[t.name]) & EVERYTHING] + [d.default]
    for v in values:
        r = write(dev, d.id, raw_of(d, float(v)), st)
        assert r.status == S.OK, (d.name, v)
        assert r.value == raw_of(d, float(v))
    if d.type == "u32":
        beyond = [int(d.min) - 1] if d.min > 0 else []
        beyond += [int(d.max) + 1] if d.max < 0xFFFFFFFF else []
    else:
        beyond = [f32_step(nearest_f32(d.min), -1), f32_step(nearest_f32(d.max), +1), f32_bits(math.nan),
                  f32_bits(math.inf)]
    assert beyond, f"{d.name}: a range that is everything"
    for b in beyond:
        r = write(dev, d.id, b, st)
        assert r.status == S.OUT_OF_RANGE, (d.name, b)
        assert r.value == raw_of(d, float(d.default)), f"{d.name}: a refused write changed the value"


@pytest.mark.parametrize("state", list(P.BoardState), ids=lambda s: s.name.lower())
@pytest.mark.parametrize("d", SPECS, ids=lambda d: d.name)
def test_every_register_is_writable_in_exactly_its_spec_states(d: P.RegisterSpec, state: P.BoardState) -> None:
    dev = make()
    v = d.min if d.default == d.max else d.max
    if d.values == "feature_bits":
        v = EVERYTHING
    want = S.READ_ONLY if not d.writable else S.OK if state in d.writable_in else S.WRONG_STATE
    r = write(dev, d.id, raw_of(d, float(v)), state)
    assert r.status == want
    if want == S.OK:
        assert dev.regs.raw(d.id) == raw_of(d, float(v))
    elif d.name != "loop_rate":
        assert dev.regs.raw(d.id) == raw_of(d, float(d.default))


def test_force_shaping_registers_wait_for_a_state_without_force() -> None:
    streams = {"tool_state_rate", "patch_state_rate", "force_report_rate", "nodes_per_update"}
    for d in SPECS:
        assert bool(d.writable_in & P.DRIVING_STATES) == (d.name in streams), d.name


def test_unknown_ids_are_answered_unknown() -> None:
    dev = make()
    for rid in range(256):
        if rid in P.REGISTER_SPECS:
            continue
        assert read(dev, rid).status == S.UNKNOWN_REGISTER
        assert write(dev, rid, 0, P.BoardState.IDLE).status == S.UNKNOWN_REGISTER


def test_features_the_board_lacks_are_unsupported() -> None:
    sticky = int(P.FeatureBits.STICKY_NODE)
    dev = make(sticky)
    for d in SPECS:
        if supported(d, sticky):
            continue
        assert read(dev, d.id).status == S.UNSUPPORTED_FEATURE, d.name
        assert write(dev, d.id, raw_of(d, d.default), writable_state(d)).status == S.UNSUPPORTED_FEATURE, d.name
    tech = int(P.Register.TECHNIQUE)
    assert write(dev, tech, int(P.Technique.SHRINK_FACE), P.BoardState.IDLE).status == S.UNSUPPORTED_FEATURE
    assert write(dev, tech, int(P.Technique.PUSH_FACE), P.BoardState.IDLE).status == S.UNSUPPORTED_FEATURE
    assert write(dev, tech, int(P.Technique.STICKY_NODE), P.BoardState.IDLE).status == S.OK
    fe = int(P.Register.FEATURES_ENABLED)
    assert write(dev, fe, sticky | int(P.FeatureBits.CUTTING), P.BoardState.IDLE).status == S.UNSUPPORTED_FEATURE
    assert write(dev, fe, sticky, P.BoardState.IDLE).status == S.OK


def test_checks_run_in_the_spec_order() -> None:
    dev = make(int(P.FeatureBits.STICKY_NODE))
    ready = P.BoardState.READY
    assert write(dev, int(P.Register.LOOP_RATE), 0xFFFFFFFF, ready).status == S.READ_ONLY
    assert write(dev, int(P.Register.TECHNIQUE), 7, ready).status == S.OUT_OF_RANGE
    assert write(dev, int(P.Register.CUT_THRESHOLD), f32_bits(-1.0), ready).status == S.OUT_OF_RANGE
    assert write(dev, int(P.Register.CUT_THRESHOLD), f32_bits(1.0), ready).status == S.UNSUPPORTED_FEATURE
    assert write(dev, int(P.Register.TECHNIQUE), 2, ready).status == S.UNSUPPORTED_FEATURE
    assert write(dev, int(P.Register.FORCE_LIMIT), f32_bits(1.0), ready).status == S.WRONG_STATE


def test_applied_registers_take_effect() -> None:
    """The registers the emulated board applies itself: limits, watchdog timeout and ramp."""
    dev = make()
    idle = P.BoardState.IDLE
    assert write(dev, int(P.Register.FORCE_LIMIT), f32_bits(2.0), idle).status == S.OK
    assert write(dev, int(P.Register.SLEW_LIMIT), f32_bits(300.0), idle).status == S.OK
    assert write(dev, int(P.Register.WATCHDOG_TIMEOUT), 30, idle).status == S.OK
    assert write(dev, int(P.Register.WATCHDOG_RAMP), 7, idle).status == S.OK
    assert dev.output.limits.max_force_n == pytest.approx(2.0)
    assert dev.output.limits.max_slew_n_per_s == pytest.approx(300.0)
    assert (dev.watchdog.timeout_ticks, dev.watchdog.ramp_ticks) == (30, 7)  # ms at 1 kHz
