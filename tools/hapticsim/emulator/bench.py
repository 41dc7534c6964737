"""Emulator benchmarks (never run by the tests): `python -m hapticsim.emulator.bench [--quick]`.

Table 1, real time. What loop rate the emulator reaches, next to a baseline measured in the same run:
an empty 1 kHz loop on the same clock (the jitter the OS alone gives). Rows: the bare patch loop and
the whole device tick (patch loop, safety, codec, python-can virtual bus, mechanism and hand) as fast
as they go, then the whole emulator paced at 1 kHz, with its jitter and missed deadlines.

Table 2, force agreement against run time. The reference is a full mesh (a 15 x 15 grid, all nodes
simulated, 20 propagation passes a tick so it is converged each tick), a numpy stand-in for the host's
full-mesh reference (the C++ host physics is not callable from here yet). The emulator runs only the
local patch around the contact, its ring held where the "host" last said: never (ring at home), at
20 Hz, or every tick, copied from the reference. Error of the haptic normal force (RMS and max, N and
% of the peak) next to the cost per tick. Same trajectory for all rows: press 4 mm, hold, slide 6 mm.
"""
from __future__ import annotations

import argparse
import os
import time
import uuid

import numpy as np

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import can  # noqa: E402

from .emulator import Emulator  # noqa: E402
from .host_stub import HostStub  # noqa: E402
from .patch import Patch, grid_patch  # noqa: E402
from .patch_loop import LoopConfig, PatchLoop, Technique  # noqa: E402
from .scenarios import make_scenario  # noqa: E402
from .timebase import RealTimeClock  # noqa: E402

UP = np.array([0.0, 0.0, 1.0])


def _rate_row(name: str, seconds_per_tick: float, base: float) -> str:
    """base: the bare 9-node patch loop measured in the same run (the ratio column)."""
    return (f"| {name:<46} | {seconds_per_tick * 1e6:10.1f} | {1.0 / seconds_per_tick:9.0f} | "
            f"{seconds_per_tick / 1e-3:8.2f} | {seconds_per_tick / base:9.2f} |")


def table_real_time(quick: bool) -> None:
    n_rt = 500 if quick else 2000
    # Baseline: the empty paced loop.
    rt = RealTimeClock(1e-3)
    t0 = time.perf_counter()
    for _ in range(n_rt):
        rt.wait_next()
    base_wall = (time.perf_counter() - t0) / n_rt
    base = rt.stats.summary()
    print("\nTable 1: loop rate (machine load average %.1f)" % os.getloadavg()[0])
    print("| loop                                           | us / tick  | max Hz    | x 1 ms   | x base    |")
    print("|------------------------------------------------|------------|-----------|----------|-----------|")
    rows_out: list[tuple[str, float]] = [("empty loop paced at 1 kHz", base_wall)]
    for rows in (5, 6, 7):
        p = grid_patch(rows=rows, cols=rows)
        loop = PatchLoop(p, LoopConfig())
        c = p.homes[p.faces[p.contact_face]].mean(axis=0) - 0.003 * UP
        n = 300 if quick else 1500
        loop.tick(c, UP)
        t0 = time.perf_counter()
        for _ in range(n):
            loop.tick(c, UP)
        per = (time.perf_counter() - t0) / n
        board = int((~p.ring).sum())
        rows_out.append((f"patch loop only, {board} board + {rows * 4 - 4} ring nodes", per))
    for rows in (5, 6):  # 7 x 7 has 72 faces, more than the protocol's 64
        emu, host, hb = _device_rig(rows)
        n = 300 if quick else 1500
        t0 = time.perf_counter()
        for k in range(n):
            emu.step()
            if k % 50 == 0:
                host.heartbeat()
                _drain(hb)
        per = (time.perf_counter() - t0) / n
        rows_out.append((f"device + codec + bus + hand, {int((rows - 2) ** 2)} board nodes", per))
        emu.link.bus.shutdown()
        hb.shutdown()
    emu, host, hb = _device_rig(5)
    rt = RealTimeClock(1e-3)
    t0 = time.perf_counter()
    for k in range(n_rt):
        rt.wait_next()
        emu.step()
        if k % 50 == 0:
            host.heartbeat()
            _drain(hb)
    wall = (time.perf_counter() - t0) / n_rt
    s = rt.stats.summary()
    rows_out.append(("whole emulator paced at 1 kHz, 9 board nodes", wall))
    base_loop = rows_out[1][1]  # baseline: the bare 9-node patch loop of this run
    for name, per in rows_out:
        print(_rate_row(name, per, base_loop))
    print("\n| paced loop                  | ticks | missed | late p50 us | late p99 us | late max us |")
    print("|-----------------------------|-------|--------|-------------|-------------|-------------|")
    print(f"| baseline (empty)            | {base['ticks']:5.0f} | {base['missed']:6.0f} | {base['p50_us']:11.1f} | "
          f"{base['p99_us']:11.1f} | {base['max_us']:11.1f} |")
    print(f"| emulator (9 board nodes)    | {s['ticks']:5.0f} | {s['missed']:6.0f} | {s['p50_us']:11.1f} | "
          f"{s['p99_us']:11.1f} | {s['max_us']:11.1f} |")
    emu.link.bus.shutdown()
    hb.shutdown()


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


def _trajectory(c: np.ndarray, quick: bool) -> np.ndarray:
    n_press, n_hold, n_slide = (150, 50, 150) if quick else (300, 200, 300)
    pts = [c + 0.001 * UP - min(1.0, k / n_press) * 0.005 * UP for k in range(n_press + n_hold)]
    end = pts[-1]
    pts += [end + np.array([0.006 * k / n_slide, 0.0, 0.0]) for k in range(1, n_slide + 1)]
    return np.array(pts)


def _sub_patch(rows: int, spacing: float, full_rows: int) -> tuple[Patch, np.ndarray]:
    """A rows x rows patch aligned on the centre cell of the full grid; returns it and, per patch node,
    the index of the same node in the full grid."""
    full_centre = (full_rows - 1) // 2
    sub_centre = (rows - 1) // 2
    off = full_centre - sub_centre
    p = grid_patch(rows=rows, cols=rows, spacing=spacing, origin=(off * spacing, off * spacing, 0.0))
    idx = np.array([(i + off) * full_rows + (j + off) for i in range(rows) for j in range(rows)])
    return p, idx


def table_agreement(quick: bool) -> None:
    full_rows, spacing = 15, 0.01
    full = grid_patch(rows=full_rows, cols=full_rows, spacing=spacing)
    cap = (400, 2000, 1000)
    ref = PatchLoop(full, LoopConfig(iterations=20, capacity=cap))
    c = full.homes[full.faces[full.contact_face]].mean(axis=0)
    pts = _trajectory(c, quick)
    t0 = time.perf_counter()
    ref_f, ref_x = [], []
    for p in pts:
        ref_f.append(ref.tick(p, UP).normal_force)
        ref_x.append(ref.x.copy())
    ref_cost = (time.perf_counter() - t0) / len(pts)
    ref_f = np.array(ref_f)
    peak = np.abs(ref_f).max()
    print(f"\nTable 2: haptic normal force vs the full-mesh reference ({full_rows}x{full_rows} grid, "
          f"{len(pts)} ticks, peak {peak:.3f} N, sticky node)")
    print("| configuration                          | us / tick | x ref  | RMS err N | max err N | max err % |")
    print("|----------------------------------------|-----------|--------|-----------|-----------|-----------|")
    print(f"| reference: full mesh, 20 passes/tick   | {ref_cost * 1e6:9.0f} | {1.0:6.3f} | {0.0:9.4f} | "
          f"{0.0:9.4f} | {0.0:9.2f} |")
    for rows in (5, 7):
        for iters in (1, 4):
            for ring_every in (0, 50, 1):
                sub, idx = _sub_patch(rows, spacing, full_rows)
                loop = PatchLoop(sub, LoopConfig(iterations=iters))
                ring_nodes = np.flatnonzero(sub.ring)
                f = []
                cost = 0.0
                for k, p in enumerate(pts):
                    if ring_every and k % ring_every == 0:
                        loop.set_ring(ring_nodes, ref_x[k - 1][idx[ring_nodes]] if k else sub.homes[ring_nodes])
                    t1 = time.perf_counter()
                    f.append(loop.tick(p, UP).normal_force)
                    cost += time.perf_counter() - t1
                err = np.array(f) - ref_f
                ring = {0: "ring at home", 50: "ring at 20 Hz", 1: "ring every tick"}[ring_every]
                name = f"patch {rows}x{rows}, {iters} pass, {ring}"
                per = cost / len(pts)
                print(f"| {name:<38} | {per * 1e6:9.0f} | {per / ref_cost:6.3f} | {np.sqrt(np.mean(err ** 2)):9.4f} | "
                      f"{np.abs(err).max():9.4f} | {np.abs(err).max() / peak * 100:9.2f} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="shorter runs")
    args = ap.parse_args()
    table_real_time(args.quick)
    table_agreement(args.quick)


if __name__ == "__main__":
    main()
