"""Emulator benchmarks (never run by the tests): `python -m hapticsim.emulator.bench [--quick]`.

Table 1, real time: the whole emulator (patch loop, safety, codec, python-can virtual bus, mechanism and
hand; 9 board nodes) paced at 1 kHz by the catch-up loop of timebase.py, next to a re-anchoring loop as
the baseline row, run in the same process and interleaved (baseline, catch-up, baseline, catch-up) so a
change of machine load hits both: rate reached, lateness of each tick's start (p50/p99/max), missed ticks (started a period or
more late), periods lost, CPU time per tick. The machine load is printed with the table.

Table 2, force agreement against run time, per scenario (press-slide, jerk, tremor of scenarios.py, an
ideal position-controlled tool): the reference is the host's C++ full-mesh solve (host/contact
`hapticsim-contact-reference`, reference.py: the whole 15 x 15 grid in static equilibrium with the
sticky node on the tool, Newton-converged at every sample). Baseline row: the emulator's own numpy full
mesh (all nodes, 20 passes a tick). Then the emulator's local patch (7 x 7) with 1 or 4 passes a
tick and its ring held at home, updated at 20 Hz or every tick from the numpy full mesh (standing in for
the host's propagation). Error of the haptic normal force (p50/p95/max, N, and max as % of the peak)
next to the cost per tick; the reference's own cost per sample is its wall time (process included).
"""
from __future__ import annotations

import gc
import os
import time
import uuid

import numpy as np

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import can  # noqa: E402

from hapticsim import cliargs
from .emulator import Emulator  # noqa: E402
from .host_stub import HostStub  # noqa: E402
from .patch import Patch, grid_patch  # noqa: E402
from .patch_loop import LoopConfig, PatchLoop, Technique  # noqa: E402
from .reference import find_reference, reference_forces  # noqa: E402
from .scenarios import make_scenario  # noqa: E402
from .timebase import RealTimeClock  # noqa: E402

UP = np.array([0.0, 0.0, 1.0])


class ReanchoringClock:
    """The baseline row of Table 1, a simpler real-time loop than timebase.RealTimeClock: float perf_counter
    deadlines, a 0.2 ms spin, and a re-anchored schedule after every tick more than one period late (the
    lost periods are never made up), lateness appended to a list."""

    def __init__(self, period_s: float = 1e-3, spin_s: float = 2e-4) -> None:
        self.period_s, self.spin_s = period_s, spin_s
        self.t0 = time.perf_counter()
        self.ticks = 0
        self.missed = 0
        self.late_s: list[float] = []

    def wait_next(self) -> None:
        self.ticks += 1
        deadline = self.t0 + self.ticks * self.period_s
        now = time.perf_counter()
        if now > deadline + self.period_s:
            self.missed += 1
            self.t0 = now - self.ticks * self.period_s
            deadline = now
        remaining = deadline - now - self.spin_s
        if remaining > 0:
            time.sleep(remaining)
        while time.perf_counter() < deadline:
            pass
        self.late_s.append(time.perf_counter() - deadline)


def _paced(emu: Emulator, host: HostStub, hb: can.BusABC, clock: str, seconds: float) -> dict[str, float]:
    """The whole emulator (patch loop, safety, codec, bus, mechanism and hand) paced at 1 kHz."""
    n = int(round(seconds * 1000))
    gc.collect()
    if clock == "catch-up":
        gc.freeze()
    rt: RealTimeClock | ReanchoringClock = RealTimeClock(1e-3) if clock == "catch-up" else ReanchoringClock(1e-3)
    cpu0, t0 = time.thread_time(), time.perf_counter()
    for k in range(n):
        rt.wait_next()
        emu.step()
        if k % 50 == 0:
            host.heartbeat()
            _drain(hb)
    wall = time.perf_counter() - t0
    cpu = time.thread_time() - cpu0
    gc.unfreeze()
    if isinstance(rt, RealTimeClock):
        st = rt.stats.summary()
        late = np.array(rt.stats.late_s[:n]) * 1e6
        missed, skipped = st["missed"], st["skipped"]
    else:
        late = np.array(rt.late_s) * 1e6
        # The re-anchoring loop counts a missed tick only when it re-anchors; count both ways here.
        missed, skipped = float(np.sum(late >= 1000.0)), float(rt.missed)
    return {"rate": n / wall, "p50": float(np.percentile(late, 50)), "p99": float(np.percentile(late, 99)),
            "max": float(late.max()), "missed": missed, "lost": 1000.0 * wall - n if clock == "re-anchoring" else skipped,
            "cpu_us": cpu / n * 1e6}


def table_real_time(quick: bool) -> None:
    seconds = 2.0 if quick else 10.0
    load0 = os.getloadavg()[0]
    rows: list[tuple[str, dict[str, float]]] = []
    for clock in ("re-anchoring", "catch-up", "re-anchoring", "catch-up"):  # interleaved, so a change of machine load hits both
        emu, host, hb = _device_rig(5)
        rows.append((clock, _paced(emu, host, hb, clock, seconds)))
        emu.link.bus.shutdown()
        hb.shutdown()
    load1 = os.getloadavg()[0]
    print(f"\nTable 1: the whole emulator paced at 1 kHz, 9 board nodes, {seconds:.0f} s per row, python-can "
          f"virtual bus; machine load average {load0:.1f} -> {load1:.1f} (2 cores)")
    print("| loop                                     | rate Hz | x base | late p50 us | late p99 us | late max us |"
          " missed | lost/skipped | CPU us/tick |")
    print("|------------------------------------------|---------|--------|-------------|-------------|-------------|"
          "--------|--------------|-------------|")
    base = next(r for c, r in rows if c == "re-anchoring")["rate"]
    for i, (clock, r) in enumerate(rows):
        name = ("baseline: re-anchoring loop" if clock == "re-anchoring" else "catch-up loop (sleep+spin)") + \
            f" #{i // 2 + 1}"
        print(f"| {name:<40} | {r['rate']:7.1f} | {r['rate'] / base:6.3f} | {r['p50']:11.1f} | {r['p99']:11.1f} | "
              f"{r['max']:11.1f} | {r['missed']:6.0f} | {r['lost']:12.0f} | {r['cpu_us']:11.1f} |")
    print("(missed: ticks that started a period or more late; lost/skipped: periods the baseline dropped by "
          "re-anchoring, deadlines the catch-up loop gave up after a stall of > 20 periods)")


def _drain(bus: can.BusABC) -> None:
    while bus.recv(timeout=0.0) is not None:
        pass


def _device_rig(rows: int) -> tuple[Emulator, HostStub, can.BusABC]:
    ch = f"bench-{uuid.uuid4().hex}"
    hb = can.Bus(interface="virtual", channel=ch)
    eb = can.Bus(interface="virtual", channel=ch)
    patch = grid_patch(rows=rows, cols=rows)
    c = np.array([0.05, 0.05, 0.0])
    origin = c - patch.homes[patch.faces[patch.contact_face]].mean(axis=0)
    traj = make_scenario("hold", c)
    emu = Emulator(eb, traj)
    host = HostStub(hb)
    host.identity_request()
    host.heartbeat()
    host.download(patch, origin)
    # Skip the approach: start pressed.
    while emu.t < 0.8:
        emu.step()
        if int(emu.t * 1000) % 50 == 0:
            host.heartbeat()
            _drain(hb)
    return emu, host, hb


def _sub_patch(rows: int, spacing: float, full_rows: int) -> tuple[Patch, np.ndarray]:
    """A rows x rows patch aligned on the centre cell of the full grid; returns it and, per patch node,
    the index of the same node in the full grid."""
    full_centre = (full_rows - 1) // 2
    sub_centre = (rows - 1) // 2
    off = full_centre - sub_centre
    p = grid_patch(rows=rows, cols=rows, spacing=spacing, origin=(off * spacing, off * spacing, 0.0))
    idx = np.array([(i + off) * full_rows + (j + off) for i in range(rows) for j in range(rows)])
    return p, idx


def _errors(f: np.ndarray, ref: np.ndarray, peak: float) -> str:
    e = np.abs(f - ref)
    return (f"{np.percentile(e, 50):9.4f} | {np.percentile(e, 95):9.4f} | {e.max():9.4f} | "
            f"{e.max() / peak * 100:8.1f} |")


def table_agreement(quick: bool) -> None:
    """Table 2: the emulator's haptic normal force against the host's C++ full-mesh reference."""
    exe, why = find_reference()
    if exe is None:
        print(f"\nTable 2 skipped: {why}")
        return
    full_rows, spacing = 15, 0.01
    full = grid_patch(rows=full_rows, cols=full_rows, spacing=spacing)
    c = full.homes[full.faces[full.contact_face]].mean(axis=0)
    every = 20 if quick else 10
    scenarios = ("press-slide",) if quick else ("press-slide", "jerk", "tremor")
    for scen in scenarios:
        traj = make_scenario(scen, c)
        ticks = int(traj.end_time * 1000)
        pts = np.array([traj.position((k + 1) * 1e-3) for k in range(ticks)])
        sample = np.arange(every - 1, ticks, every)          # ticks the reference is evaluated on
        axes = np.tile(UP, (len(sample), 1))
        t0 = time.perf_counter()
        ref = reference_forces(exe, full, Technique.STICKY_NODE, (sample + 1) * 1e-3, pts[sample], axes)
        ref_cost = (time.perf_counter() - t0) / len(sample)
        ref_fn = ref[:, 3]                                    # outward normal of the flat grid: +z
        peak = float(np.abs(ref_fn).max())
        print(f"\nTable 2 ({scen}): haptic normal force vs the host's C++ full-mesh reference "
              f"({exe.name}, {full_rows}x{full_rows} grid, sticky node, Newton-converged every sample), "
              f"{len(sample)} samples (every {every} ticks of {ticks}), peak {peak:.3f} N; "
              f"load average {os.getloadavg()[0]:.1f}")
        print("| configuration                                 | us / tick | x base | err p50 N | err p95 N | "
              "err max N | max % pk |")
        print("|-----------------------------------------------|-----------|--------|-----------|-----------|"
              "-----------|----------|")
        print(f"| {'reference: C++ full mesh (host/contact)':<45} | {ref_cost * 1e6:9.0f} |      - |         0 |"
              f"         0 |         0 |      0.0 |")
        # Baseline: the emulator's own numpy full mesh (all 225 nodes, 20 passes a tick).
        loop = PatchLoop(full.copy(), LoopConfig(iterations=20, capacity=(400, 2000, 1000)))
        f_full, x_full = np.zeros(ticks), np.zeros((ticks, full.node_count, 3))
        cost = 0.0
        for k in range(ticks):
            t1 = time.perf_counter()
            f_full[k] = loop.tick(pts[k], UP).normal_force
            cost += time.perf_counter() - t1
            x_full[k] = loop.x
        base = cost / ticks
        print(f"| baseline: numpy full mesh, 20 passes/tick     | {base * 1e6:9.0f} | {1.0:6.3f} | "
              f"{_errors(f_full[sample], ref_fn, peak)}")
        # 7 x 7 only: the slides go 15 mm from the centre, onto faces of a 5 x 5 patch's ring, where a
        # host would have handed off the next patch long before (the bench has no hand-off).
        for rows in (7,):
            for iters in (1, 4):
                for ring_every in (0, 50, 1):
                    sub, idx = _sub_patch(rows, spacing, full_rows)
                    loop = PatchLoop(sub, LoopConfig(iterations=iters))
                    ring_nodes = np.flatnonzero(sub.ring)
                    f = np.zeros(ticks)
                    cost = 0.0
                    for k in range(ticks):
                        if ring_every and k % ring_every == 0 and k:
                            # The host's ring update: where the full mesh had those nodes a tick ago.
                            loop.set_ring(ring_nodes, x_full[k - 1][idx[ring_nodes]])
                        t1 = time.perf_counter()
                        f[k] = loop.tick(pts[k], UP).normal_force
                        cost += time.perf_counter() - t1
                    ring = {0: "ring at home", 50: "ring at 20 Hz", 1: "ring every tick"}[ring_every]
                    name = f"patch {rows}x{rows}, {iters} pass/tick, {ring}"
                    per = cost / ticks
                    print(f"| {name:<45} | {per * 1e6:9.0f} | {per / base:6.3f} | {_errors(f[sample], ref_fn, peak)}")


def main() -> None:
    ap = cliargs.Parser(prog="hapticsim.emulator.bench", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="shorter runs")
    args = ap.parse_args()
    table_real_time(args.quick)
    table_agreement(args.quick)


if __name__ == "__main__":
    main()
