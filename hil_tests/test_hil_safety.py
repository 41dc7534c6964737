"""The watchdog (host silence: force to zero within the bound, latching, re-arming) and bus faults (loss,
corruption, delay, duplicates, a babbling node at high priority, bus-off and recovery): the device stays
safe, the host resynchronises, nothing crashes or hangs. Bounds are asserted in device time (board ticks)."""
from __future__ import annotations

import time

import numpy as np
import pytest

from hapticsim import protocol as P

from .bench import RESYNC_S, UP, Bench, contact_centre, tick_diff
from .host_driver import HostTimeout
from .report import BenchReport

DEPTH = 0.003
WATCHDOG_MS = 200
FAULT_WATCHDOG_MS = 500     # bus-fault tests: the watchdog stays on, with room for a loaded machine


def _pressed(bench: Bench, watchdog_ms: int) -> float:
    """Armed and pressing 3 mm; returns the normal force of the hold."""
    bench.require_motion()
    bench.bring_up(watchdog_ms=watchdog_ms)
    c = contact_centre(bench.patch)
    hold = bench.press(c - DEPTH * UP, hold_s=0.3)
    tail = hold[len(hold) // 2:]
    f = float(np.mean([r.normal for r in tail]))
    # |F| of the hold: on a board that feeds back the whole net force it exceeds the normal.
    bench.hold_magnitude = float(np.mean([np.linalg.norm(r.force) for r in tail]))
    assert f > 0.05
    return f


def _rearm(bench: Bench) -> None:
    """The host's resynchronisation: a new handshake, the running heartbeat, the explicit arm (which alone
    clears a latched watchdog expiry)."""
    h = bench.host
    h.handshake(timeout=10.0)
    h.start_heartbeat()
    bench.arm()
    h.wait_until(lambda: h.board_state() in (P.BoardState.READY, P.BoardState.IN_CONTACT), 10.0, "board re-armed")


def _assert_safe(reps: list[P.ForceReport], limit: float) -> float:
    mags = [float(np.linalg.norm(r.force)) for r in reps]
    assert all(np.isfinite(m) for m in mags), "non-finite force reported"
    worst = max(mags, default=0.0)
    assert worst <= limit * 1.0001, f"|F| = {worst} N beyond the force limit {limit} N"
    return worst


def test_watchdog_zeroes_force_latches_and_rearms(bench: Bench, bench_report: BenchReport) -> None:
    f0 = _pressed(bench, WATCHDOG_MS)
    h = bench.host
    rate = bench.loop_rate()
    # Host silence: no heartbeat, nothing else. The host's LAST frame is a time-sync request: every valid
    # host frame but a handshake feeds the watchdog, and the reply carries the board tick at which the board
    # took it in, so the silence starts at a known device tick (a force report received before the silence
    # only bounds it: on a loaded machine the reports reach the host late, which overstated the expiry).
    h.stop_heartbeat()
    time.sleep(0.05)
    sync = None
    for _ in range(5):
        sync = h.time_sync(timeout=1.0)
        if sync is not None:
            break
    assert sync is not None, "no time_sync reply: cannot mark the start of the silence in device time"
    silent_wall = h.last_tx_wall
    silent_tick = sync[1] & 0xFFFF         # the device tick of the last host frame (16-bit like fault.tick)
    fault = h.wait_for(P.Fault, lambda f: bool(f.raised & P.FaultBits.WATCHDOG_EXPIRED), timeout=10.0,
                       since=silent_wall, what="(watchdog expiry)")
    zero = h.wait_for(P.ForceReport, lambda r: r.force == (0.0, 0.0, 0.0), timeout=5.0, since=silent_wall,
                      what="(zero force)")
    expiry_ms = tick_diff(fault.tick, silent_tick) * 1000.0 / rate
    ramp_ms = tick_diff(zero.tick, fault.tick) * 1000.0 / rate
    reps = h.all(P.ForceReport, silent_wall)
    bench_report.figure("watchdog", "last host frame -> expiry (device time)", expiry_ms, "ms",
                        f"timeout {WATCHDOG_MS} ms")
    bench_report.figure("watchdog", "expiry -> zero force (device time)", ramp_ms, "ms")
    xs = [tick_diff(r.tick, silent_tick) / rate for r in reps]
    bench_report.plot("watchdog", "watchdog", f"Host silent at t = 0 (watchdog {WATCHDOG_MS} ms): ramp to zero",
                      "device time (s)", "|F| (N)", [("board", xs, [float(np.linalg.norm(r.force)) for r in reps])])
    # The safety bound, in device time: expiry the timeout after the last host frame (a tick of rounding and
    # one of frame handling either way), zero force within the ramp the board documents (20 ms) after it.
    tick_ms = 1000.0 / rate
    assert tick_diff(fault.tick, silent_tick) < 0x8000, "expiry before the last host frame"
    assert WATCHDOG_MS - 2 * tick_ms <= expiry_ms <= WATCHDOG_MS + 2 * tick_ms
    assert ramp_ms <= 25.0
    m0 = bench.hold_magnitude
    assert all(np.linalg.norm(r.force) <= m0 * 1.05 + 1e-3 for r in reps), "force rose after the silence"
    # Latching: heartbeats and a new handshake do not re-arm; force stays zero.
    t_hb = time.monotonic()
    h.start_heartbeat()
    h.handshake()
    latched = bench.device_ticks(0.4)
    assert all(r.force == (0.0, 0.0, 0.0) for r in latched if r.tick != zero.tick)
    # The report tells the truth: the normal force the hand feels is zero too, while the technique, the tool
    # still pressing, keeps requesting its force beside it.
    assert all(r.normal == 0.0 for r in latched if r.tick != zero.tick), "a normal force reported with the output off"
    assert float(np.mean([r.requested_normal for r in latched])) == pytest.approx(f0, rel=0.05)
    hb = h.wait_for(P.HeartbeatBoard, timeout=3.0, since=t_hb)
    assert hb.state == P.BoardState.TIMEOUT and hb.faults & P.FaultBits.WATCHDOG_EXPIRED
    # Re-arming: the explicit arm; the tool still presses: the force comes back.
    _rearm(bench)
    back = bench.device_ticks(0.4)
    f1 = float(np.mean([r.normal for r in back[len(back) // 2:]]))
    assert f1 == pytest.approx(f0, rel=0.05)
    bench_report.figure("watchdog", "force before / after re-arm", f"{f0:.4f} / {f1:.4f}", "N")


FAULTS = [
    ("loss-1pct", "drop", {"p": 0.01}),
    ("loss-5pct", "drop", {"p": 0.05}),
    ("loss-20pct", "drop", {"p": 0.20}),
    ("corrupt-5pct", "corrupt", {"p": 0.05, "retransmit": 0}),
    ("delay-5ms", "delay", {"us": 5000, "jitter_us": 2000}),
    ("duplicate-10pct", "duplicate", {"p": 0.10}),
]


@pytest.mark.parametrize("name,kind,params", FAULTS, ids=[f[0] for f in FAULTS])
def test_bus_fault_device_stays_safe_host_resynchronises(bench: Bench, bench_report: BenchReport, name: str,
                                                         kind: str, params: dict[str, float]) -> None:
    bench.require_faults()
    f0 = _pressed(bench, FAULT_WATCHDOG_MS)
    h = bench.host
    limit = float(P.REGISTERS[int(P.Register.FORCE_LIMIT)][5])
    ctl = bench.ctl
    ctl.reset_stats("can0")
    t0 = time.monotonic()
    ctl.fault("can0", kind, **params)
    # Under the fault the host keeps working: register reads (retried) and time syncs.
    reads = retries = 0
    rtts: list[float] = []
    t_end = time.monotonic() + 1.5
    while time.monotonic() < t_end:
        seq_before = h._reg_seq
        try:
            rep = h.read_register(P.Register.FORCE_LIMIT, timeout=2.0, retry=0.1)
            assert rep.status == P.RegisterStatus.OK
            reads += 1
        except HostTimeout:
            pass
        retries += ((h._reg_seq - seq_before) & 0xFF) - 1
        rt = h.time_sync(timeout=0.2)
        if rt is not None:
            rtts.append(rt[0])
    stats = ctl.stats("can0")
    ctl.clear_faults("can0")
    during = h.all(P.ForceReport, t0)
    worst = _assert_safe(during, limit)
    beats = [m.seq for m in h.all(P.HeartbeatBoard, t0)]
    steps = [(b - a) & 0xFF for a, b in zip(beats, beats[1:])]
    gaps = sum(d - 1 for d in steps if d > 1)
    repeats = sum(1 for d in steps if d == 0)
    # Resynchronisation after the fault: the board answers, and the press gives the same force again.
    assert bench.device.alive()
    if h.board_state() not in (P.BoardState.READY, P.BoardState.IN_CONTACT):
        _rearm(bench)
    assert h.read_register(P.Register.WATCHDOG_TIMEOUT).value == FAULT_WATCHDOG_MS
    back = bench.device_ticks(0.3)
    f1 = float(np.mean([r.normal for r in back[len(back) // 2:]]))
    t = f"fault[{name}]"
    bench_report.figure(t, "register reads ok / retries", f"{reads} / {retries}", "")
    bench_report.figure(t, "board heartbeats lost / seen twice (seq)", f"{gaps} / {repeats}", "")
    bench_report.figure(t, "host decode errors", float(len(h.decode_errors)), "")
    bench_report.figure(t, "bus: dropped / lost_corrupt / duplicated / errors",
                        f"{stats.get('dropped')} / {stats.get('lost_corrupt')} / {stats.get('duplicated')} / "
                        f"{stats.get('errors')}", "frames")
    if rtts:
        bench_report.figure(t, "time-sync round trip p50 / p99", f"{1e3 * np.percentile(rtts, 50):.2f} / "
                            f"{1e3 * np.percentile(rtts, 99):.2f}", "ms (wall)")
    bench_report.figure(t, "largest |F| under the fault", worst, "N", f"limit {limit:g} N")
    assert reads > 0, "the host never got a register reply through the fault"
    assert f1 == pytest.approx(f0, rel=0.05)


def test_babbling_node_at_high_priority(bench: Bench, bench_report: BenchReport) -> None:
    bench.require_faults()
    f0 = _pressed(bench, FAULT_WATCHDOG_MS)
    h = bench.host
    limit = float(P.REGISTERS[int(P.Register.FORCE_LIMIT)][5])
    last_before = h.last(P.ForceReport)
    assert last_before is not None
    t0 = time.monotonic()
    # Identifier 0x001 beats every protocol frame in arbitration. Whether the host's heartbeat (0x021, above
    # the board's streams) still squeezes through the gaps decides whether the board times out; both are
    # safe outcomes, checked below. What must not happen: unbounded force, a crash, a board that stays dumb.
    bench.ctl.babble("can0", 0x001, length=8, period_us=0)
    time.sleep(1.2)
    stats = bench.ctl.stats("can0")
    t_off = time.monotonic()
    bench.ctl.babble_off("can0")
    got_through = len([r for r in h.timed(P.ForceReport, t0 + 0.1) if r.wall < t_off])
    resumed = h.wait_for(P.HeartbeatBoard, timeout=10.0, since=t_off + 0.2, what="after the babble stopped")
    assert bench.device.alive()
    _assert_safe(h.all(P.ForceReport, t0), limit)
    expired = bool(resumed.faults & P.FaultBits.WATCHDOG_EXPIRED) or resumed.state == P.BoardState.TIMEOUT
    if expired:
        h.wait_for(P.ForceReport, lambda r: r.force == (0.0, 0.0, 0.0), timeout=5.0, since=t0)
        _rearm(bench)
    else:
        assert resumed.state in (P.BoardState.READY, P.BoardState.IN_CONTACT)
    back = bench.device_ticks(0.3)
    f1 = float(np.mean([r.normal for r in back[len(back) // 2:]]))
    span_ms = tick_diff(back[0].tick, last_before.tick) * 1000.0 / bench.loop_rate()
    # The host resynchronises: a handshake and a register read answered again (no hang: a bounded wait).
    t_sync = time.monotonic()
    h.handshake(timeout=RESYNC_S)
    assert h.read_register(P.Register.FORCE_LIMIT).status == P.RegisterStatus.OK
    bench_report.figure("babble", "babble off -> handshake answered again", time.monotonic() - t_off, "s (wall)",
                        f"handshake itself {time.monotonic() - t_sync:.2f} s")
    bench_report.figure("babble", "babbled frames / bus load while babbling",
                        f"{stats.get('babbled')} / {stats.get('load')}", "")
    bench_report.figure("babble", "host decode errors (babble frames)", float(len(h.decode_errors)), "")
    bench_report.figure("babble", "board force reports that got through while babbling", float(got_through), "")
    bench_report.figure("babble", "device time across the babble", span_ms, "ms")
    bench_report.figure("babble", "watchdog expired", "yes" if expired else "no (host heartbeat got through)", "")
    assert f1 == pytest.approx(f0, rel=0.05)


def test_bus_off_and_recovery(bench: Bench, bench_report: BenchReport) -> None:
    bench.require_faults()
    f0 = _pressed(bench, FAULT_WATCHDOG_MS)
    h = bench.host
    ctl = bench.ctl
    dev_port = bench.node_port()
    host_port = int(getattr(bench.bus, "local_port"))
    # Recovery is the test's decision here (a controller that would auto-recover in 128 x 11 bits hides it).
    ctl.config("can0", auto_recover=0)
    try:
        _bus_off_sequence(bench, bench_report, f0, dev_port, host_port)
    finally:
        ctl.config("can0", auto_recover=1)


def _bus_off_sequence(bench: Bench, bench_report: BenchReport, f0: float, dev_port: int, host_port: int) -> None:
    h = bench.host
    ctl = bench.ctl
    # 1. The device's controller goes bus off: its frames stop; it recovers and the host hears it again.
    ctl.set_node("can0", port=dev_port, busoff=True)
    time.sleep(0.3)
    node = ctl.node("can0", dev_port)
    ctl.set_node("can0", port=dev_port, recover=True)
    t1 = time.monotonic()
    h.wait_for(P.HeartbeatBoard, timeout=5.0, since=t1, what="after the device's bus-off recovery")
    # 2. The host's controller goes bus off for longer than the watchdog: the board times out safely.
    # A short watchdog for this phase: the bound is in device time, and the emulated board on a loaded
    # machine can run well below real time (the wall-clock second of bus-off may be fewer board ticks).
    bench.write_config(P.Register.WATCHDOG_TIMEOUT, 100)
    t2 = time.monotonic()
    ctl.set_node("can0", port=host_port, busoff=True)
    time.sleep(1.0)
    ctl.set_node("can0", port=host_port, recover=True)
    h.wait_until(lambda: any(f.raised & P.FaultBits.WATCHDOG_EXPIRED for f in h.all(P.Fault, t2))
                 or h.board_state() == P.BoardState.TIMEOUT, 10.0, "watchdog expiry during the host's bus-off")
    h.wait_for(P.ForceReport, lambda r: r.force == (0.0, 0.0, 0.0), timeout=5.0, since=t2)
    _rearm(bench)
    bench.write_config(P.Register.WATCHDOG_TIMEOUT, FAULT_WATCHDOG_MS)
    back = bench.device_ticks(0.3)
    f1 = float(np.mean([r.normal for r in back[len(back) // 2:]]))
    bench_report.figure("bus-off", "device node while bus off", f"state={node.get('state')} "
                        f"busoff_count={node.get('busoff_count')}", "")
    bench_report.figure("bus-off", "force before / after recovery", f"{f0:.4f} / {f1:.4f}", "N")
    assert node.get("state") == "busoff"
    assert f1 == pytest.approx(f0, rel=0.05)
