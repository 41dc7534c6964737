"""Handshake, capability report, registers (read, write, bad value, unknown id)."""
from __future__ import annotations

import time

import pytest

from hapticsim import protocol as P

from .bench import Bench
from .host_driver import bits_f32
from .report import BenchReport


def test_handshake_reports_capabilities(bench: Bench, bench_report: BenchReport) -> None:
    ident = bench.host.handshake()
    assert (ident.version_major, ident.version_minor) == P.PROTOCOL_VERSION
    assert ident.loop_rate > 0
    # The board must be able to hold the patches the protocol promises it.
    assert 1 <= ident.max_nodes <= P.CAPACITIES["patch_nodes"]
    assert 1 <= ident.max_springs <= P.CAPACITIES["patch_springs"]
    assert ident.features & (P.FeatureBits.STICKY_NODE | P.FeatureBits.SHRINK_FACE | P.FeatureBits.PUSH_FACE), \
        "a board without any contact technique"
    hb = bench.host.wait_for(P.HeartbeatBoard, timeout=3.0, what="(board heartbeat)")
    assert hb.state in (P.BoardState.IDLE, P.BoardState.BOOT)
    bench_report.figure("handshake", "loop rate (identity)", float(ident.loop_rate), "Hz")
    bench_report.figure("handshake", "features", f"0x{int(ident.features):02X}", "")
    bench_report.figure("handshake", "serial", f"0x{int(ident.serial):08X}", "")


@pytest.mark.parametrize("reg", [P.Register.FORCE_LIMIT, P.Register.WATCHDOG_TIMEOUT, P.Register.TECHNIQUE,
                                 P.Register.HEARTBEAT_RATE])
def test_register_reads_back_its_default(bench: Bench, reg: P.Register) -> None:
    rep = bench.host.read_register(reg)
    assert rep.status == P.RegisterStatus.OK
    name, rtype, _u, _lo, _hi, default, _w = P.REGISTERS[int(reg)]
    value = bits_f32(rep.value) if rtype == "f32" else rep.value
    assert value == pytest.approx(default), name


def test_register_write_then_read_back(bench: Bench) -> None:
    h = bench.host
    w = h.write_register(P.Register.FORCE_LIMIT, 3.25)
    assert w.status == P.RegisterStatus.OK and bits_f32(w.value) == pytest.approx(3.25)
    r = h.read_register(P.Register.FORCE_LIMIT)
    assert bits_f32(r.value) == pytest.approx(3.25)
    w = h.write_register(P.Register.HEARTBEAT_RATE, 50)
    assert w.status == P.RegisterStatus.OK
    # The board applies it: heartbeats now come at 50 Hz of device time (uptime is in device ms).
    first = h.wait_for(P.HeartbeatBoard, timeout=3.0)
    later = h.wait_for(P.HeartbeatBoard, lambda m: m.uptime >= first.uptime + 200, timeout=10.0)
    beats = [m for m in h.all(P.HeartbeatBoard) if first.uptime <= m.uptime <= later.uptime]
    assert len(beats) == pytest.approx(1 + (later.uptime - first.uptime) / 20, abs=2)


@pytest.mark.parametrize("reg,value,status", [
    (P.Register.FORCE_LIMIT, 25.0, P.RegisterStatus.OUT_OF_RANGE),
    (P.Register.FORCE_LIMIT, float("nan"), P.RegisterStatus.OUT_OF_RANGE),
    (P.Register.WATCHDOG_TIMEOUT, 5, P.RegisterStatus.OUT_OF_RANGE),
    (P.Register.LOOP_RATE, 500, P.RegisterStatus.READ_ONLY),
])
def test_bad_register_write_is_refused_and_keeps_the_value(bench: Bench, reg: P.Register, value: float,
                                                           status: P.RegisterStatus) -> None:
    h = bench.host
    before = h.read_register(reg)
    rep = h.write_register(reg, value)
    assert rep.status == status
    after = h.read_register(reg)
    assert after.value == before.value
    hb = h.wait_for(P.HeartbeatBoard, timeout=3.0)
    assert not hb.faults & ~P.FaultBits.WATCHDOG_EXPIRED, "a refused write is not a fault"


def test_unknown_register_is_answered(bench: Bench) -> None:
    h = bench.host
    t0 = time.monotonic()
    h.send_raw(P.RegisterRead.ID, bytes([0x7E, 9]))  # 0x7E is no register id

    def answered() -> bool:
        # A decoder that keeps unknown ids gives the reply; one that rejects them counts a decode error.
        if any(int(r.reg) == 0x7E and r.seq == 9 and r.status == P.RegisterStatus.UNKNOWN_REGISTER
               for r in h.all(P.RegisterReply, t0)):
            return True
        return any(e.startswith("0x202") for e in h.decode_errors)

    h.wait_until(answered, 3.0, "an unknown_register reply to register 0x7E")
    assert h.read_register(P.Register.FORCE_LIMIT).status == P.RegisterStatus.OK  # still talking
