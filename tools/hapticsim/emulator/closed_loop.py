"""Hand, mechanism and board in one closed loop.

Each board tick: the board reads the quantised encoders (tool point), computes and commands a force;
the mechanism then integrates `substeps` physics steps under that motor force and the hand's impedance
force, so the rendered force acts back on the hand. The board is anything with
`tick(tool_point) -> force`, which lets the same loop run the bare numpy patch loop (no protocol) or the
full emulated Device.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from .hand import ScriptedHand
from .mechanism import CartesianMechanism
from .patch_loop import PatchLoop
from .safety import OutputLimits, OutputStage

Vec = npt.NDArray[np.float64]
BoardFn = Callable[[Vec], npt.NDArray[np.floating]]


@dataclass
class Trace:
    """One row per board tick: what the plotting tools read (see cli.py for the log file columns)."""
    t: list[float] = field(default_factory=list)
    target: list[Vec] = field(default_factory=list)
    position: list[Vec] = field(default_factory=list)
    measured: list[Vec] = field(default_factory=list)
    force: list[Vec] = field(default_factory=list)
    hand_force: list[Vec] = field(default_factory=list)

    def arrays(self) -> dict[str, npt.NDArray[np.float64]]:
        return {k: np.asarray(getattr(self, k)) for k in ("t", "target", "position", "measured", "force",
                                                          "hand_force")}


class ClosedLoop:
    def __init__(self, board: BoardFn, hand: ScriptedHand, mechanism: CartesianMechanism, dt: float = 1e-3,
                 substeps: int = 10, record: bool = True) -> None:
        """record=False keeps no trace (a run of any length holds the same memory); last_measured is the tick's
        encoder reading either way."""
        self.board = board
        self.record = record
        self.last_measured = mechanism.measured_position()
        self.hand = hand
        self.mech = mechanism
        self.dt = dt
        self.substeps = substeps
        self.t = 0.0
        self.trace = Trace()
        self.force = np.zeros(3)

    def step(self) -> None:
        x_meas = self.mech.measured_position()
        self.last_measured = x_meas
        self.force = np.asarray(self.board(x_meas), dtype=np.float64)
        h = self.dt / self.substeps
        fh = np.zeros(3)
        # The hand's intent changes slowly next to a tick: sample it once at the tick midpoint and
        # interpolate, then let only the impedance (fast) part follow the substeps.
        xd0, vd = self.hand.target(self.t + 0.5 * self.dt)
        # The substeps in plain floats: the hand impedance k (xd - x) + b (vd - v) on three-element
        # numpy arrays costs more in call overhead than the arithmetic, four times a tick.
        k_h, b_h = self.hand.impedance.stiffness, self.hand.impedance.damping
        x0, v0 = xd0.tolist(), vd.tolist()
        motor = self.force.tolist()
        mech = self.mech
        r = mech.p.drum_radius_m
        org = mech.p.origin_m.tolist()
        fh_l = [0.0, 0.0, 0.0]
        for k in range(self.substeps):
            off = (k + 0.5) * h - 0.5 * self.dt
            q, qd = mech.q, mech.qd
            fh_l = [k_h * (x0[i] + v0[i] * off - (org[i] + r * float(q[i]))) + b_h * (v0[i] - r * float(qd[i]))
                    for i in range(3)]
            mech.step(motor, fh_l, h)
            self.t += h
        if not self.record:
            return
        fh = np.array(fh_l)
        tr = self.trace
        tr.t.append(self.t)
        tr.target.append(self.hand.trajectory.position(self.t))
        tr.position.append(self.mech.position())
        tr.measured.append(x_meas)
        tr.force.append(self.force.copy())
        tr.hand_force.append(fh)

    def run(self, duration: float) -> Trace:
        for _ in range(int(round(duration / self.dt))):
            self.step()
        return self.trace


def bare_board(loop: PatchLoop, limits: OutputLimits | None = None,
               axis: tuple[float, float, float] = (0.0, 0.0, 1.0)) -> BoardFn:
    """The patch loop plus the output stage, without protocol: for closed-loop tests of the physics."""
    stage = OutputStage(limits or OutputLimits(tick_period_s=loop.config.dt))

    def tick(p: Vec) -> npt.NDArray[np.floating]:
        out = loop.tick(p, axis)
        return stage.step(out.force, 1.0).force

    return tick
