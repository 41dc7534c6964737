"""Timing: loop rate, stream rates, latency percentiles and bus load, measured and reported; asserted only
for the safety bounds (force limit and slew limit of the commanded force), in device time."""
from __future__ import annotations

import time

import numpy as np

from hapticsim import protocol as P

from .bench import UP, Bench, contact_centre, tick_diff
from .host_driver import HostTimeout
from .report import BenchReport


def test_loop_and_stream_rates_latency_and_bus_load(bench: Bench, bench_report: BenchReport) -> None:
    # No patch needed: the rates, the round trip and the load are those of an armed board's streams.
    h = bench.host
    try:
        bench.bring_up(load=bench.device.patches_known)
    except HostTimeout:
        if bench.device.patches_known:
            raise
        # A board that cannot be armed here (no patch, no command): measure what an idle board streams.
    rate = bench.loop_rate()
    t0 = time.monotonic()
    hb0 = h.wait_for(P.HeartbeatBoard, timeout=3.0, since=t0)
    # One second of device time, by the board's own uptime.
    h.wait_for(P.HeartbeatBoard, lambda m: m.uptime >= hb0.uptime + 1000, timeout=30.0, what="(1 s of uptime)")
    reps = h.all(P.ForceReport, t0)
    rtts: list[float] = []
    misses = 0
    for _ in range(40):
        rt = h.time_sync(timeout=0.5)
        if rt is not None:
            rtts.append(rt[0])
        else:
            misses += 1
            if misses >= 3 and not rtts:
                break   # the board does not answer time_sync: reported as no figure, not waited on
    t1 = time.monotonic()
    hb1 = h.last(P.HeartbeatBoard)
    assert hb1 is not None
    dev_s = (hb1.uptime - hb0.uptime) / 1000.0
    wall_s = max(r.wall for r in h.timed(P.HeartbeatBoard, t0)) - min(r.wall for r in h.timed(P.HeartbeatBoard, t0))
    span = tick_diff(reps[-1].tick, reps[0].tick) / rate if len(reps) > 1 else 0.0

    def per_device_second(cls: type, tick_of: object) -> float:
        msgs = h.all(cls, t0)
        ticks = [int(getattr(m, str(tick_of))) for m in msgs]
        if len(ticks) < 2:
            return 0.0
        d = sum(tick_diff(b, a) for a, b in zip(ticks, ticks[1:]))
        return (len(ticks) - 1) / (d / rate) if d else 0.0

    stats = bench.ctl.stats("can0") if bench.ctl is not None else {}
    ids = bench.ctl.ids("can0") if bench.ctl is not None else {}
    T = "timing"
    bench_report.figure(T, "loop rate (identity)", float(rate), "Hz")
    bench_report.figure(T, "device time / wall time (real-time factor)", dev_s / wall_s if wall_s else 0.0, "",
                        "below 1 when the emulated board misses deadlines on a loaded machine")
    bench_report.figure(T, "force_report rate", len(reps) / span if span else 0.0, "Hz (device)", "set 500")
    bench_report.figure(T, "tool_state rate", per_device_second(P.ToolState, "tick"), "Hz (device)", "set 100")
    bench_report.figure(T, "patch_state rate (slices)", per_device_second(P.PatchState, "tick"), "Hz (device)",
                        "set 50")
    hbs = h.all(P.HeartbeatBoard, t0)
    hb_rate = (len(hbs) - 1) / ((hbs[-1].uptime - hbs[0].uptime) / 1000.0) if len(hbs) > 1 else 0.0
    bench_report.figure(T, "heartbeat rate", hb_rate, "Hz (device)", "set 50")
    bench_report.figure(T, "time_sync requests unanswered", float(misses), "")
    if rtts:
        a = np.array(rtts) * 1e3
        for q in (50, 90, 99):
            bench_report.figure(T, f"host<->board round trip p{q} (time_sync)", float(np.percentile(a, q)), "ms (wall)")
        bench_report.figure(T, "round trip max", float(a.max()), "ms (wall)")
    if stats:
        bench_report.figure(T, "bus load (last second)", 100.0 * float(stats.get("load", 0.0)), "%",
                            f"{stats.get('bitrate')}/{stats.get('data_bitrate')} bit/s")
        top = sorted(ids.items(), key=lambda kv: -float(kv[1].get("load", 0.0) or 0.0))[:5]
        bench_report.figure(T, "busiest ids (load %)", ", ".join(f"0x{k}:{100 * float(v.get('load', 0)):.2f}"
                                                                for k, v in top), "")
    if rtts:
        bench_report.plot(T, "latency", "Host <-> board round trip (time_sync request -> reply)", "sample",
                          "ms (wall)", [("round trip", list(range(len(rtts))), [1e3 * r for r in rtts])])
    assert dev_s > 0 and t1 > t0


def test_force_and_slew_limits_hold_in_device_time(bench: Bench, bench_report: BenchReport) -> None:
    """An extreme press against tight limits: |F| never beyond force_limit, never faster than slew_limit. The
    report's force and normal are the commanded ones (within the limit), the technique's request rides beside
    them (requested_normal, beyond it)."""
    bench.require_motion()
    force_limit, slew_limit = 0.5, 20.0     # N, N/s: both bind on a 6 mm press of the stiff patch
    from .bench import make_patch
    patch = make_patch(ks=5000.0)
    h = bench.host
    # Limits before arming: a board may refuse configuration while it drives (the firmware does).
    bench.expect_ok(h.write_register(P.Register.FORCE_LIMIT, force_limit))
    bench.expect_ok(h.write_register(P.Register.SLEW_LIMIT, slew_limit))
    bench.bring_up(P.Technique.STICKY_NODE, patch, force_rate=1000)
    c = contact_centre(patch)
    t0 = time.monotonic()
    bench.move(c + 0.001 * UP, 0.2)
    bench.device_ticks(0.25)
    bench.move(c - 0.006 * UP, 0.02)          # a jab: the requested force jumps by several newtons
    bench.device_ticks(0.2)
    bench.move(c + 0.01 * UP, 0.02)           # and a sudden release
    bench.device_ticks(0.2)
    reps = h.all(P.ForceReport, t0)
    rate = bench.loop_rate()
    ticks = np.array([tick_diff(r.tick, reps[0].tick) for r in reps], dtype=np.float64)
    mag = np.array([np.linalg.norm(r.force) for r in reps])
    requested = np.array([abs(r.requested_normal) for r in reps])
    commanded_normal = np.array([abs(r.normal) for r in reps])
    dt = np.diff(ticks) / rate
    ok = dt > 0
    slew = np.abs(np.diff(mag))[ok] / dt[ok]
    T = "limits"
    bench_report.figure(T, "largest requested normal force", float(requested.max()), "N")
    bench_report.figure(T, "largest commanded |F|", float(mag.max()), "N", f"force_limit {force_limit} N")
    bench_report.figure(T, "largest |dF|/dt (device time)", float(slew.max()), "N/s", f"slew_limit {slew_limit} N/s")
    bench_report.plot(T, "limits", "Jab into a stiff patch against force and slew limits", "device time (s)",
                      "force (N)", [("requested normal", list(ticks / rate), list(requested)),
                                    ("commanded |F|", list(ticks / rate), list(mag))],
                      [("force_limit", force_limit)])
    assert requested.max() > 2 * force_limit, "the jab did not test the limit"
    assert mag.max() <= force_limit * (1 + 1e-4)
    assert commanded_normal.max() <= force_limit * (1 + 1e-4) + 1e-3, \
        f"reported normal force {commanded_normal.max():.3f} N beyond the force limit {force_limit} N"
    # |F| travels as three fixed-point components (1 mN): between two reports the quantisation alone can
    # change |F| by up to sqrt(3) mN, which over a report interval of dt is sqrt(3) mN / dt of apparent slew.
    slack = np.sqrt(3.0) * 1e-3 / dt[ok]
    assert np.all(slew <= slew_limit * (1 + 1e-3) + slack), \
        f"|dF|/dt up to {slew.max():.2f} N/s against slew_limit {slew_limit} N/s (+ quantisation)"
