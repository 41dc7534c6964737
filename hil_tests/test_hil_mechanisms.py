"""The material's spring mechanisms on every board, carried by the patch (protocol 2.4): return half-spring
feedback (claims 10-12, 40-44: patch_download.return_scale) changes the force on the hand and not the deformation,
and the [0130] power law (patch_download.spring_power) changes the force curve."""
from __future__ import annotations

import time

import numpy as np
import pytest

from hapticsim import protocol as P
from hapticsim.protocol import node_stream
from hapticsim.emulator.patch import grid_patch

from .bench import UP, Bench, contact_centre, reference_normal
from .report import BenchReport


def _press_and_lift(bench: Bench, patch_id: int, depth: float, **patch_fields: float) -> tuple[float, float]:
    """Loads the grid patch with `patch_fields` (patch_id), presses `depth` at the contact face's centre, lifts.
    Returns the hold's mean normal force and the deepest board node the board streamed (m, < 0)."""
    ks = patch_fields.pop("ks", 200.0)
    home_ks = patch_fields.pop("home_ks", 50.0)
    patch = grid_patch(patch_id=patch_id, ks=ks, home_ks=home_ks)
    for k, v in patch_fields.items():
        setattr(patch, k, v)
    bench.load(patch)
    c = contact_centre(patch)
    t0 = time.monotonic()
    hold = bench.press(c - depth * UP, hold_s=0.5)
    tail = hold[len(hold) // 2:]
    force = float(np.mean([r.normal for r in tail]))
    deepest = 0.0
    for s in bench.host.all(P.PatchState, t0):
        if s.patch_id != patch_id:
            continue
        d = np.array(node_stream.unpack(int(s.scale), s.nodes), dtype=np.float64).reshape(-1, 3)
        deepest = min(deepest, float(d[:, 2].min()))
    bench.move(c + 0.005 * UP, 0.2)
    bench.device_ticks(0.3)
    return force, deepest


def test_return_half_springs_change_the_feedback_and_not_the_deformation(bench: Bench,
                                                                          bench_report: BenchReport) -> None:
    bench.require_motion()
    bench.bring_up()
    _press_and_lift(bench, 9, 0.002)  # the first press after the bring-up settles the tool (not measured)
    net, d_net = _press_and_lift(bench, 2, 0.003)
    ret, d_ret = _press_and_lift(bench, 3, 0.003, return_scale=2.0)
    name = "return half-springs"
    bench_report.figure(name, "normal force, net spring force / return halves x2", f"{net:.4f} / {ret:.4f}", "N")
    bench_report.figure(name, "deepest node, net / return halves", f"{1e3 * d_net:.3f} / {1e3 * d_ret:.3f}", "mm")
    assert net > 0.05
    assert ret > 1.15 * net, (net, ret)
    assert d_net < -5e-4 and abs(d_ret - d_net) < 0.1 * abs(d_net), (d_net, d_ret)


def test_the_power_law_changes_the_force_curve(bench: Bench, bench_report: BenchReport) -> None:
    """The same two presses (2 and 3 mm) on the Hooke sheet and on a square-law sheet: the board's force at each
    follows the host's model of that patch (the emulator's loop, the law included), and the two laws' curves
    differ (the sheet stiffens with depth under both, by different amounts)."""
    bench.require_motion()
    bench.bring_up()
    _press_and_lift(bench, 9, 0.002)  # the first press after the bring-up settles the tool (not measured)
    depths = (0.002, 0.003)
    laws = {"hooke": {}, "square": {"ks": 1e5, "home_ks": 2.5e4, "spring_power": 2.0}}
    ratios: dict[str, tuple[float, float]] = {}
    for k, (law, fields) in enumerate(laws.items()):
        board = [_press_and_lift(bench, 2 + 2 * k + j, d, **dict(fields))[0] for j, d in enumerate(depths)]
        patch = grid_patch(ks=fields.get("ks", 200.0), home_ks=fields.get("home_ks", 50.0))
        patch.spring_power = fields.get("spring_power", 0.0)
        c = contact_centre(patch)
        model = [reference_normal(patch, P.Technique.STICKY_NODE, c - d * UP) for d in depths]
        assert min(board) > 0.02, (law, board)
        ratios[law] = (board[1] / board[0], model[1] / model[0])
        bench_report.figure("power law", f"{law}: force at 3 mm over 2 mm, board / model",
                            f"{ratios[law][0]:.3f} / {ratios[law][1]:.3f}", "")
        assert board[1] / board[0] == pytest.approx(model[1] / model[0], rel=0.06), (law, board, model)
    assert abs(ratios["square"][1] - ratios["hooke"][1]) > 0.15 * ratios["hooke"][1], ratios
