"""Cross-check: the emulator's numpy patch loop (written from the patent) and the C++ firmware core,
fed the same patch and tool trajectory, agree on the rendered haptic force vector (the normal component
along the outward normal by default, the whole net spring force as the option, [0095]) and the contact face.

The C++ side is hapticsim/emulator/replay/core_replay.cpp, compiled here against firmware/core (or
$HAPTICSIM_CORE_REPLAY). Both are compared where both have converged: in the holds after a press and
after a slide (the core runs its propagation loop to convergence every tick, the emulator one bounded
number of passes a tick, so they differ while the tool moves and meet when it stops).
"""
from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest

from hapticsim.emulator.crosscheck import build_replay, parse_output, run_numpy, write_replay
from hapticsim.emulator.patch import grid_patch
from hapticsim.emulator.patch_loop import Combine, ForceRendering, LoopConfig, Technique

UP = np.array([0.0, 0.0, 1.0])
# Stated tolerance in the holds: 0.1 % of the force + 10 uN.
REL, ABS = 1e-3, 1e-5
HOLDS = ((370, 400), (770, 800))


@pytest.fixture(scope="module")
def replay(tmp_path_factory: pytest.TempPathFactory) -> Path:
    exe, why = build_replay(tmp_path_factory.mktemp("replay"))
    if exe is None:
        pytest.skip(why)
    return exe


def press_hold_slide_hold(c: np.ndarray) -> np.ndarray:
    pts = [c + 0.001 * UP - min(1.0, k / 100) * 0.005 * UP for k in range(150)]
    pts += [pts[-1]] * 250
    base = pts[-1]
    pts += [base + np.array([0.003 * k / 150, 0.001 * k / 150, 0.0]) for k in range(1, 151)]
    pts += [pts[-1]] * 250
    return np.array(pts)


def both(replay: Path, technique: Technique, combine: Combine, push_on_current: bool = True,
         rendering: ForceRendering = ForceRendering.NORMAL) -> tuple[np.ndarray, np.ndarray]:
    patch = grid_patch(rows=6, cols=6)
    pts = press_hold_slide_hold(patch.homes[patch.faces[patch.contact_face]].mean(axis=0))
    axes = np.tile(UP, (len(pts), 1))
    cfg = LoopConfig(technique=technique, combine=combine, iterations=8, push_on_current=push_on_current,
                     rendering=rendering)
    ours = run_numpy(patch, cfg, pts, axes)
    r = subprocess.run([str(replay)], input=write_replay(patch, cfg, pts, axes), capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    theirs = parse_output(r.stdout)
    assert theirs.shape == ours.shape
    return ours, theirs


def test_replay_writer_covers_the_patch() -> None:
    patch = grid_patch(rows=6, cols=6)
    pts = press_hold_slide_hold(patch.homes[patch.faces[patch.contact_face]].mean(axis=0))
    text = write_replay(patch, LoopConfig(), pts, np.tile(UP, (len(pts), 1)))
    assert text.count("\n") == 1 + 36 + 1 + len(patch.springs) + 1 + len(patch.faces) + 8 + len(pts)
    assert "np." not in text  # plain numbers a C++ stream can read


def tangential(rows: np.ndarray) -> np.ndarray:
    """|F - (F . n) n| of output rows on this flat patch (outward normal +z)."""
    return np.hypot(rows[:, 0], rows[:, 1])


@pytest.mark.parametrize("rendering", list(ForceRendering), ids=lambda r: r.name.lower())
@pytest.mark.parametrize("technique,combine", [(Technique.STICKY_NODE, Combine.MEAN),
                                               (Technique.SHRINK_FACE, Combine.MEAN),
                                               (Technique.SHRINK_FACE, Combine.WEIGHTED)])
def test_emulator_and_firmware_core_agree(replay: Path, technique: Technique, combine: Combine,
                                          rendering: ForceRendering) -> None:
    ours, theirs = both(replay, technique, combine, rendering=rendering)
    assert np.array_equal(ours[:, 4], theirs[:, 4])  # in contact on the same ticks
    assert np.array_equal(ours[:, 5], theirs[:, 5])  # on the same face, through the slide
    for a, b in HOLDS:
        f = np.linalg.norm(theirs[a:b, :3], axis=1).max()  # the rendered force's magnitude
        diff = np.abs(ours[a:b, :4] - theirs[a:b, :4]).max()  # the rendered vector and the normal component
        assert diff <= REL * f + ABS, f"ticks {a}-{b}: force differs by {diff:.3g} N of {f:.3g} N"
        assert np.abs(theirs[a:b, 3]).max() > 0.1
    if rendering == ForceRendering.NORMAL:
        assert tangential(theirs).max() <= 1e-9 and tangential(ours).max() <= 1e-9


def test_the_vector_comparison_sees_the_tangential_part(replay: Path) -> None:
    """The sticky node sits on a face corner beside the tool point: its net spring force has a tangential part
    that the vector rendering keeps and the normal rendering drops, on both sides, with the same normal."""
    normal, normal_core = both(replay, Technique.STICKY_NODE, Combine.MEAN, rendering=ForceRendering.NORMAL)
    vector, vector_core = both(replay, Technique.STICKY_NODE, Combine.MEAN, rendering=ForceRendering.VECTOR)
    for a, b in HOLDS:
        f = np.abs(vector_core[a:b, 3]).max()
        assert tangential(vector_core[a:b]).min() > 0.1 * f and tangential(vector[a:b]).min() > 0.1 * f
        assert np.abs(normal_core[a:b, :3] - vector_core[a:b, :3]).max() > 0.1 * f  # a comparison that can fail
        assert np.abs(normal_core[a:b, 3] - vector_core[a:b, 3]).max() <= REL * f + ABS
        assert np.abs(normal[a:b, 3] - vector[a:b, 3]).max() <= REL * f + ABS


# Push face, one reading of [0100] on both sides (the core's statement of it, implemented here
# independently in numpy): the desired push face node locations are the least-energy patch under the
# constraint "the face point with the intersection weights b is at the tool point", so each face node
# carries the share b_i of one point force at the fixed point. The core takes a block-Newton step of
# each node's 3x3 stiffness and converges every tick; the emulator an isotropic (sum of spring constants)
# step per tick and converges over ticks. Same fixed point, so the holds agree as tightly as the other
# techniques when the face is chosen on home positions: the weights b are then a function of the tool
# point alone and the constrained equilibrium is unique.
@pytest.mark.parametrize("combine", [Combine.MEAN, Combine.WEIGHTED])
def test_push_face_agrees_face_on_home(replay: Path, combine: Combine) -> None:
    ours, theirs = both(replay, Technique.PUSH_FACE, combine, push_on_current=False)
    assert np.array_equal(ours[:, 4], theirs[:, 4])
    assert np.array_equal(ours[:, 5], theirs[:, 5])
    for a, b in HOLDS:
        f = np.abs(theirs[a:b, 3]).max()
        diff = np.abs(ours[a:b, :4] - theirs[a:b, :4]).max()
        assert diff <= REL * f + ABS, f"ticks {a}-{b}: force differs by {diff:.3g} N of {f:.3g} N"
        assert f > 0.1


# As the board runs it, the face (and b) chosen on the current, deformed positions ([0108]): then every
# b on the moved face is a fixed point, and which one a hold settles on depends on the path. After the
# press both agree as above; after the 3 mm slide the emulator, which lags the tool by a few ticks
# while the core converges on each tick, comes to rest at a slightly different point of the face, so
# the stated tolerance there is 0.5 % + 10 uN.
PATH_REL = 5e-3


@pytest.mark.parametrize("combine", [Combine.MEAN, Combine.WEIGHTED])
def test_push_face_agrees_face_on_current(replay: Path, combine: Combine) -> None:
    ours, theirs = both(replay, Technique.PUSH_FACE, combine, push_on_current=True)
    assert np.array_equal(ours[:, 4], theirs[:, 4])
    assert np.array_equal(ours[:, 5], theirs[:, 5])
    for (a, b), rel in zip(HOLDS, (REL, PATH_REL)):
        f = np.abs(theirs[a:b, 3]).max()
        diff = np.abs(ours[a:b, :4] - theirs[a:b, :4]).max()
        assert diff <= rel * f + ABS, f"ticks {a}-{b}: force differs by {diff:.3g} N of {f:.3g} N"
        assert f > 0.1


def test_through_the_protocol_the_device_matches_the_core(replay: Path) -> None:
    """The same comparison end to end: the patch goes to the emulated board as a patch_download over a
    (virtual) CAN bus, quantised to the wire's 10 um positions and float32 constants; the board's force
    comes back in its own state. The core replays the patch the board decoded, in the patch frame."""
    import uuid

    import can

    from hapticsim import protocol as P
    from hapticsim.emulator.device import Device, DeviceConfig
    from hapticsim.emulator.host_stub import HostStub
    from hapticsim.emulator.link import BusLink

    origin = np.array([0.12, -0.03, 0.05])
    patch = grid_patch(rows=6, cols=6)
    ch = f"xc-{uuid.uuid4().hex}"
    hb, eb = can.Bus(interface="virtual", channel=ch), can.Bus(interface="virtual", channel=ch)
    try:
        dev = Device(DeviceConfig(iterations=8))
        link = BusLink(eb, dev)
        host = HostStub(hb)
        host.identity_request()
        host.heartbeat()
        host.download(patch, origin)
        pts = press_hold_slide_hold(origin + patch.homes[patch.faces[patch.contact_face]].mean(axis=0))
        rendered = []
        for k, p in enumerate(pts):
            if k % 50 == 0:
                host.heartbeat()
            link.poll()
            dev.tick(p)
            link.flush()
            rendered.append([*dev.last_force, dev.last_normal])
            if k == 0:
                decoded = dev.loop.patch.copy()  # what the board made of the download
                decoded.positions = decoded.homes.copy()
        while hb.recv(timeout=0.0) is not None:
            pass
        assert dev.state.name == "IN_CONTACT" and not dev.rx_errors
        assert dev.regs["technique"] == int(P.Technique.STICKY_NODE)
        cfg = dev.loop.config
        axes = np.tile(UP, (len(pts), 1))
        r = subprocess.run([str(replay)], input=write_replay(decoded, cfg, pts - origin, axes), capture_output=True,
                           text=True, timeout=300)
        assert r.returncode == 0, r.stderr
        theirs = parse_output(r.stdout)
        ours = np.array(rendered)
        for a, b in HOLDS:
            f = np.abs(theirs[a:b, 3]).max()
            # The force after the board's output stage (settled in the holds) and the normal component.
            diff = np.abs(ours[a:b] - theirs[a:b, :4]).max()
            assert diff <= REL * f + ABS, f"ticks {a}-{b}: board {ours[b - 1]} N, core {theirs[b - 1, :4]} N"
    finally:
        hb.shutdown()
        eb.shutdown()
