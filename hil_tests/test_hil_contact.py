"""Patch download (and a bad patch refused), contact force against the host's reference per technique, the
normal-only force ([0095]), sliding across faces, patch hand-off, and a cut sequence."""
from __future__ import annotations

import time

import numpy as np
import pytest

from hapticsim import protocol as P
from hapticsim.emulator.host_stub import patch_to_message

from hapticsim.emulator.patch_loop import ForceRendering, LoopConfig, PatchLoop

from .bench import UP, Bench, contact_centre, make_patch, reference_normal, tick_diff
from .report import BenchReport

DEPTH = 0.003


def _trace(reps: list[P.ForceReport], rate: int) -> tuple[list[float], list[float]]:
    if not reps:
        return [], []
    t0 = reps[0].tick
    return [tick_diff(r.tick, t0) / rate for r in reps], [float(r.normal) for r in reps]


def test_patch_download_is_accepted(bench: Bench) -> None:
    bench.bring_up()
    msg = bench.patch_msg
    assert msg is not None
    states = bench.host.all(P.PatchState)
    assert states and all(s.patch_id == msg.patch_id for s in states)
    # Every board node is streamed (nodes_per_update defaults to the capacity).
    nodes: set[int] = set()
    for s in bench.host.all(P.PatchState):
        nodes.update(range(s.first_node, s.first_node + len(s.nodes)))
    assert nodes == set(range(len(msg.nodes)))
    hb = bench.host.wait_for(P.HeartbeatBoard, timeout=3.0)
    assert hb.state == P.BoardState.READY and not hb.faults


@pytest.mark.parametrize("defect", ["spring index", "face index", "no nodes"])
def test_bad_patch_is_refused(bench: Bench, defect: str) -> None:
    h = bench.host
    h.handshake()
    h.start_heartbeat()
    good = patch_to_message(make_patch(patch_id=3))
    bad = patch_to_message(make_patch(patch_id=4))
    n = len(bad.nodes)
    if defect == "spring index":
        bad.springs[5] = P.PatchSpring(a=n + 7, b=0, k_s=100.0, k_d=0.1, rest=0.01)
    elif defect == "face index":
        bad.faces[2] = P.PatchFace(n=(0, 1, n + len(bad.ring) + 3))
    else:
        bad.nodes = []
        bad.springs = []
    bench.load(make_patch(patch_id=3))   # first: does this board take patches at all? (else a skip, with why)
    t0 = time.monotonic()
    h.send(bad)
    fault = h.wait_for(P.Fault, lambda f: bool(f.raised & P.FaultBits.PATCH_INVALID), timeout=5.0,
                       what="(patch_invalid)")
    assert fault.faults & P.FaultBits.PATCH_INVALID
    time.sleep(0.2)
    assert not any(s.patch_id == 4 for s in h.all(P.PatchState, t0)), "the board runs the refused patch"
    # Outputs are off in fault, and a new handshake recovers: the good patch then loads.
    assert all(r.force == (0.0, 0.0, 0.0) for r in h.all(P.ForceReport, time.monotonic() - 0.1))
    assert h.command(P.CommandOp.ARM).status == P.CommandStatus.FAULTS_LATCHED
    assert h.command(P.CommandOp.CLEAR_FAULT).status == P.CommandStatus.OK
    h.handshake()
    h.download(good)
    bench.arm()


CASES = [(P.Technique.STICKY_NODE, 200.0), (P.Technique.SHRINK_FACE, 200.0), (P.Technique.PUSH_FACE, 200.0),
         (P.Technique.STICKY_NODE, 5000.0)]


@pytest.mark.parametrize("technique,ks", CASES, ids=["sticky_node", "shrink_face", "push_face", "sticky_node-stiff"])
def test_contact_force_matches_host_reference(bench: Bench, bench_report: BenchReport, technique: P.Technique,
                                              ks: float) -> None:
    bench.require_motion()
    bench.require_feature(P.FeatureBits(int({0: 1, 1: 2, 2: 4}[int(technique)])))
    patch = make_patch(ks=ks)
    bench.bring_up(technique, patch)
    c = contact_centre(patch)
    t0 = time.monotonic()
    hold = bench.press(c - DEPTH * UP, hold_s=0.5)
    h = bench.host
    made = [e for e in h.all(P.ContactEvent, t0) if e.kind == P.ContactKind.CONTACT_MADE]
    assert made and made[0].face == patch.contact_face
    tool = h.last(P.ToolState)
    assert tool is not None
    point = np.array(tool.point)
    assert point == pytest.approx(c - DEPTH * UP, abs=2e-5)
    ref = reference_normal(patch, technique, point)
    limit = float(P.REGISTERS[int(P.Register.FORCE_LIMIT)][5])
    expect = min(ref, limit)
    tail = hold[len(hold) // 2:]
    measured = float(np.mean([r.normal for r in tail]))
    commanded = float(np.mean([np.linalg.norm(r.force) for r in tail]))
    # The commanded force's component along the outward normal (+z on this flat patch): every board feeds back
    # the normal component by default ([0095]; test_normal_only_force_has_no_tangential_part), which must be
    # the requested normal, bounded by the force limit.
    commanded_n = float(np.mean([r.force[2] for r in tail]))
    tangential = float(np.mean([np.hypot(r.force[0], r.force[1]) for r in tail]))
    name = f"contact[{technique.name.lower()},ks={ks:g}]"
    bench_report.figure(name, "host reference normal force", ref, "N")
    bench_report.figure(name, "board normal force (hold mean)", measured, "N",
                        f"error {100 * (measured - ref) / ref:+.2f} %")
    bench_report.figure(name, "commanded |F| (after safety stage)", commanded, "N", f"limit {limit:g} N")
    bench_report.figure(name, "commanded tangential |F_t|", tangential, "N",
                        "0: the board feeds back the normal component ([0095])")
    rate = bench.loop_rate()
    xs, ys = _trace(h.all(P.ForceReport, t0), rate)
    bench_report.plot(name, f"contact_{technique.name.lower()}_{int(ks)}", f"Press 3 mm, {technique.name.lower()}, "
                      f"k_s = {ks:g} N/m", "device time (s)", "normal force (N)", [("board", xs, ys)],
                      [("host reference", ref)])
    assert max(float(np.linalg.norm(r.force)) for r in h.all(P.ForceReport, t0)) <= limit * 1.0001
    if commanded < 0.999 * limit:
        assert measured == pytest.approx(ref, rel=0.03, abs=0.005)
        assert commanded_n == pytest.approx(expect, rel=0.03, abs=0.005)
    else:
        # Clamped to the force limit: the whole vector is scaled down, so its normal part (and a board that
        # reports the normal of the commanded force) is at most the request, never above it.
        assert 0.0 < commanded_n <= expect * 1.0001
        assert 0.0 < measured <= ref * 1.03 + 0.005


# The force report carries the force in 1 mN steps: the tangential part allowed of a normal-only force is two
# steps, or 1 % of the force where the force is larger.
TANGENTIAL_TOL_N, TANGENTIAL_TOL_REL = 0.002, 0.01


def test_normal_only_force_has_no_tangential_part(bench: Bench, bench_report: BenchReport) -> None:
    """[0095]: a sticky-node press beside the node (the tool at the contact face's centroid, the sticky node on
    its corner) pulls the node sideways, so the net spring force on it has a large tangential part; the board
    renders its normal component only, along the face's outward normal (+z on this flat patch)."""
    bench.require_motion()
    patch = make_patch()
    bench.bring_up(P.Technique.STICKY_NODE, patch)
    c = contact_centre(patch)
    hold = bench.press(c - DEPTH * UP, hold_s=0.5)
    tool = bench.host.last(P.ToolState)
    assert tool is not None
    # What the whole net spring force would have been at the tool point the board reports (the host's model with
    # the vector rendering): the test can fail, the press has a tangential part to drop.
    loop = PatchLoop(patch.copy(), LoopConfig(dt=1e-3, max_node_step=0.002, rendering=ForceRendering.VECTOR))
    point = np.array(tool.point)
    for k in range(1500):
        out = loop.tick(point + 0.005 * UP * max(0.0, 1.0 - (k + 1) / 300), UP)
    whole_t = float(np.hypot(out.force[0], out.force[1]))
    tail = hold[len(hold) // 2:]
    f = np.array([r.force for r in tail])
    tangential = np.hypot(f[:, 0], f[:, 1])
    normal = f @ UP
    worst = float(tangential.max())
    name = "normal-only force"
    bench_report.figure(name, "commanded normal force (hold mean)", float(normal.mean()), "N")
    bench_report.figure(name, "commanded tangential |F_t| (hold max)", worst, "N",
                        f"tolerance {TANGENTIAL_TOL_N:g} N or {100 * TANGENTIAL_TOL_REL:g} %")
    bench_report.figure(name, "tangential part of the whole net spring force (host model)", whole_t, "N")
    assert whole_t > 0.5 * float(out.normal_force) > 0.05
    assert normal.min() > 0.05
    assert worst <= max(TANGENTIAL_TOL_N, TANGENTIAL_TOL_REL * float(normal.max())), (
        f"the board renders {worst:.4f} N tangential against {normal.mean():.4f} N normal")
    # The normal component itself is the one the board reports.
    assert float(np.mean([r.normal for r in tail])) == pytest.approx(float(normal.mean()), rel=0.03, abs=0.003)


SLIDE_CASES = [
    pytest.param(P.Technique.PUSH_FACE, id="push_face"),
    # The sticky node hands over from node 13 (home 30,20 mm) to node 18 (30,30 mm) at the tool point
    # (30, 25) mm, the edge where the face changes too. Both equilibria are right and differ: node 18 borders
    # the ring, node 13 does not, so the step is in the technique ([0104] re-selection) on this patch, not in
    # the bus, the hand-off or the test: the host's quasi-static reference and the converged C++ core both step
    # there by most of the mean force. The report's slide[sticky_node] figure is each device's largest step.
    pytest.param(P.Technique.STICKY_NODE, id="sticky_node",
                 marks=pytest.mark.xfail(reason="sticky node: a legitimate step at the node hand-over, most of "
                                         "the mean force in the converged references (see the comment)",
                                         strict=False)),
    pytest.param(P.Technique.SHRINK_FACE, id="shrink_face"),
]


@pytest.mark.parametrize("technique", SLIDE_CASES)
def test_sliding_across_faces_keeps_the_force_continuous(bench: Bench,
                                                          bench_report: BenchReport, technique: P.Technique) -> None:
    bench.require_motion()
    bench.bring_up(technique)
    c = contact_centre(bench.patch)
    bench.press(c - DEPTH * UP, hold_s=0.2)
    h = bench.host
    t0 = time.monotonic()
    end = c - DEPTH * UP + np.array([0.008, 0.004, 0.0])
    bench.move(end, 1.0)
    reps = bench.device_ticks(1.1)
    changes = [e for e in h.all(P.ContactEvent, t0) if e.kind == P.ContactKind.FACE_CHANGED]
    assert changes, "the slide crossed no face"
    fn = np.array([r.normal for r in reps])
    ticks = np.array([tick_diff(r.tick, reps[0].tick) for r in reps])
    # Per-tick step relative to the mean force: a face change must not kick the hand.
    steps = np.abs(np.diff(fn)) / np.maximum(np.diff(ticks), 1)
    worst = float(steps.max() / fn.mean())
    name = f"slide[{technique.name.lower()}]"
    bench_report.figure(name, "face changes", float(len(changes)), "")
    bench_report.figure(name, "largest force step per tick / mean force", 100 * worst, "%")
    rate = bench.loop_rate()
    bench_report.plot(name, f"slide_{technique.name.lower()}", f"Slide 9 mm across faces, {technique.name.lower()}",
                      "device time (s)", "normal force (N)", [("board", list(ticks / rate), list(fn))])
    bench_report.figure(name, "smallest normal force while sliding", float(fn.min()), "N")
    assert np.all(fn > 0.0), "contact lost while sliding"
    assert worst < 0.15
    assert h.board_state() == P.BoardState.IN_CONTACT


def test_patch_hand_off_in_contact(bench: Bench, bench_report: BenchReport) -> None:
    bench.require_motion()
    bench.bring_up()
    c = contact_centre(bench.patch)
    before = bench.press(c - DEPTH * UP, hold_s=0.3)
    f_before = float(np.mean([r.normal for r in before[len(before) // 2:]]))
    mag_before = float(np.mean([np.linalg.norm(r.force) for r in before[len(before) // 2:]]))
    h = bench.host
    # The host hands the board a new patch (new id) while the tool presses; the old ring id goes stale.
    t0 = time.monotonic()
    new = patch_to_message(make_patch(patch_id=2))
    h.download(new)
    after = bench.device_ticks(0.4)
    states = h.all(P.PatchState, t0 + 0.05)
    assert states and states[-1].patch_id == 2
    h.send(P.RingUpdate(patch_id=1, seq=0, first_node=0, scale=0, nodes=[P.NodeDelta(d=(0, 0, 0))]))
    time.sleep(0.1)
    hb = h.wait_for(P.HeartbeatBoard, timeout=3.0)
    assert hb.state == P.BoardState.IN_CONTACT and not hb.faults
    fn = np.array([r.normal for r in after])
    f_after = float(np.mean(fn[len(fn) // 2:]))
    bench_report.figure("hand-off", "normal force before / after", f"{f_before:.4f} / {f_after:.4f}", "N")
    bench_report.figure("hand-off", "smallest normal force across the hand-off", float(fn.min()), "N")
    assert f_after == pytest.approx(f_before, rel=0.05)
    assert fn.min() > 0.0, "contact dropped across the hand-off"
    # No kick: the commanded |F| (normal and, on boards that feed it back, tangential) stays near its level.
    assert max(float(np.linalg.norm(r.force)) for r in after) <= 1.2 * mag_before + 0.01


def test_cut_sequence(bench: Bench, bench_report: BenchReport) -> None:
    bench.require_motion()
    bench.require_feature(P.FeatureBits.CUTTING)
    patch = make_patch(cut_threshold=0.6)
    bench.bring_up(P.Technique.STICKY_NODE, patch)
    c = contact_centre(patch)
    h = bench.host
    t0 = time.monotonic()
    bench.press(c - DEPTH * UP, hold_s=0.2)        # ~0.3 N: below the threshold, no cut
    assert not h.all(P.CutEvent, t0)
    bench.move(c - 0.006 * UP, 0.3)                 # ~1.07 N: through it
    bench.device_ticks(0.5)
    bench.move(c + 0.01 * UP, 0.3)                  # lift off: the cut stops
    bench.device_ticks(0.5)
    kinds = [e.kind for e in h.all(P.CutEvent, t0)]
    assert P.CutKind.THRESHOLD_CROSSED in kinds and P.CutKind.CUT_START in kinds and P.CutKind.CUT_STOP in kinds
    assert kinds.index(P.CutKind.CUT_START) < kinds.index(P.CutKind.CUT_STOP)
    first = next(e for e in h.all(P.CutEvent, t0) if e.kind == P.CutKind.THRESHOLD_CROSSED)
    # The event carries the normal force of the crossing tick's input: within one tick's change of it.
    assert first.force >= 0.6 * 0.95
    bench_report.figure("cut", "force at the threshold crossing", float(first.force), "N", "threshold 0.6 N")
    bench_report.figure("cut", "cut events", ", ".join(k.name.lower() for k in kinds), "")
    rate = bench.loop_rate()
    xs, ys = _trace(h.all(P.ForceReport, t0), rate)
    bench_report.plot("cut", "cut", "Press through the cutting threshold, then lift", "device time (s)",
                      "normal force (N)", [("board", xs, ys)], [("threshold", 0.6)])
