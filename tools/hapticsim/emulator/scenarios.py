"""Named hand scripts: trajectories relative to a point on the tissue surface (outward normal +z).

Each starts 10 mm above the surface so contact is made by the script, not at t = 0.
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt

from .hand import Jerk, Trajectory

Vec = npt.NDArray[np.float64]
UP = np.array([0.0, 0.0, 1.0])


def approach_press(c: Vec, depth: float = 0.004) -> Trajectory:
    return (Trajectory.start_at(c + 0.01 * UP).move(c + 0.001 * UP, 0.3, "approach")
            .move(c - depth * UP, 0.4, "press").hold(0.3, "hold"))


def press_slide(c: Vec, depth: float = 0.003, slide: float = 0.015) -> Trajectory:
    return (approach_press(c, depth).by([slide, 0.0, 0.0], 0.8, "slide")
            .by([0.0, slide * 0.5, 0.0], 0.4, "slide").hold(0.2).move(c + slide * np.array([1, .5, 0])
                                                                    + 0.01 * UP, 0.4, "lift-off"))


def fast_slide(c: Vec, depth: float = 0.003, slide: float = 0.03) -> Trajectory:
    """A slide across many faces (and patches) at 0.1 m/s, then back and lift-off."""
    return (approach_press(c, depth).by([slide, 0.0, 0.0], 0.3, "slide").by([-slide, 0.0, 0.0], 0.3, "slide")
            .hold(0.2).move(c + 0.01 * UP, 0.3, "lift-off"))


def lift_off(c: Vec) -> Trajectory:
    return approach_press(c).move(c + 0.01 * UP, 0.3, "lift-off").hold(0.2, "free")


def incision(c: Vec, depth: float = 0.008, stroke: float = 0.02) -> Trajectory:
    """One incision: press through the cutting threshold, draw the cautery once along +x at 5 cm/s, lift off,
    and leave the tissue alone so the cut can relax and gape."""
    return (approach_press(c, depth).by([stroke, 0.0, 0.0], 0.4, "cut").move(c + stroke * np.array([1, 0, 0])
                                                                             + 0.01 * UP, 0.3, "lift-off")
            .hold(1.0, "release"))


def cutting_strokes(c: Vec, depth: float = 0.008, stroke: float = 0.01, strokes: int = 3) -> Trajectory:
    """Back-and-forth strokes over one line: every return re-enters the cut already made."""
    t = approach_press(c, depth)
    for _ in range(strokes):
        t.by([stroke, 0.0, 0.0], 0.3, "cut").by([-stroke, 0.0, 0.0], 0.3, "cut")
    return t.move(c + 0.01 * UP, 0.3, "lift-off")


def tremor(c: Vec) -> Trajectory:
    t = approach_press(c, 0.003).hold(1.0, "tremor")
    t.tremor_amplitude_m = 2.0e-4
    return t


def sudden_jerk(c: Vec) -> Trajectory:
    t = approach_press(c, 0.002).hold(0.6, "hold")
    t.jerks.append(Jerk(t.end_time - 0.4, np.array([0.004, 0.0, -0.004])))
    return t


def hold_still(c: Vec) -> Trajectory:
    return approach_press(c, 0.003).hold(1.0, "hold")


SCENARIOS: dict[str, Callable[[Vec], Trajectory]] = {
    "press": approach_press,
    "press-slide": press_slide,
    "slide-fast": fast_slide,
    "lift-off": lift_off,
    "cut": incision,
    "cut-strokes": cutting_strokes,
    "tremor": tremor,
    "jerk": sudden_jerk,
    "hold": hold_still,
}


def make_scenario(name: str, contact_point: npt.ArrayLike) -> Trajectory:
    if name not in SCENARIOS:
        raise ValueError(f"scenario {name!r}: expected one of {', '.join(sorted(SCENARIOS))}")
    return SCENARIOS[name](np.asarray(contact_point, dtype=np.float64))
