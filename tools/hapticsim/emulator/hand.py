"""The scripted hand: a trajectory of desired handle positions and the hand's impedance.

The hand holds the handle through a stiffness and a damping (a human grip is roughly 200-1000 N/m and
2-10 N s/m): it applies F_hand = K (x_d - x) + B (v_d - v). The device's rendered force moves the handle
against that impedance, so the force acts back on the hand (closed loop) and the tool sinks into stiff
tissue less than the script asks, as a real hand does.

Trajectories are pieces of minimum-jerk motion (smooth: no velocity steps unless a jerk is scripted)
plus optional tremor (a physiological 8-12 Hz oscillation) and sudden jerks (a fast step).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

Vec = npt.NDArray[np.float64]


def min_jerk(s: float) -> float:
    """Normalised minimum-jerk profile, 0 at s<=0 and 1 at s>=1, with zero velocity and acceleration
    at both ends."""
    s = min(max(s, 0.0), 1.0)
    return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)


@dataclass
class Segment:
    t0: float
    duration: float
    start: Vec
    end: Vec
    label: str


@dataclass
class Jerk:
    t0: float
    offset: Vec
    duration: float = 0.005      # a 5 ms step: fast next to the hand, slow next to a 1 ms tick


@dataclass
class Trajectory:
    segments: list[Segment] = field(default_factory=list)
    tremor_amplitude_m: float = 0.0
    tremor_hz: float = 9.0
    jerks: list[Jerk] = field(default_factory=list)

    @staticmethod
    def start_at(p: npt.ArrayLike) -> "Trajectory":
        t = Trajectory()
        q = np.asarray(p, dtype=np.float64)
        t.segments.append(Segment(0.0, 0.0, q, q, "start"))
        return t

    @property
    def end_time(self) -> float:
        s = self.segments[-1]
        return s.t0 + s.duration

    @property
    def last(self) -> Vec:
        return self.segments[-1].end

    def move(self, to: npt.ArrayLike, duration: float, label: str = "move") -> "Trajectory":
        self.segments.append(Segment(self.end_time, duration, self.last, np.asarray(to, dtype=np.float64), label))
        return self

    def by(self, delta: npt.ArrayLike, duration: float, label: str = "move") -> "Trajectory":
        return self.move(self.last + np.asarray(delta, dtype=np.float64), duration, label)

    def hold(self, duration: float, label: str = "hold") -> "Trajectory":
        return self.move(self.last, duration, label)

    def label_at(self, t: float) -> str:
        for s in self.segments:
            if s.t0 <= t < s.t0 + s.duration:
                return s.label
        return self.segments[-1].label

    def position(self, t: float) -> Vec:
        x = self.segments[-1].end.copy()
        for s in self.segments:
            if t < s.t0 + s.duration:
                x = s.start + (s.end - s.start) * (min_jerk((t - s.t0) / s.duration) if s.duration > 0 else 1.0)
                break
        if self.tremor_amplitude_m > 0.0:
            w = 2.0 * np.pi * self.tremor_hz
            # Three incommensurate phases so the tremor is not confined to one line.
            x = x + self.tremor_amplitude_m * np.array([np.sin(w * t), np.sin(1.13 * w * t + 1.0),
                                                        0.5 * np.sin(0.87 * w * t + 2.0)])
        for j in self.jerks:
            x = x + j.offset * min_jerk((t - j.t0) / j.duration)
        return x

    def velocity(self, t: float, h: float = 1e-5) -> Vec:
        return (self.position(t + h) - self.position(t - h)) / (2.0 * h)


@dataclass
class HandImpedance:
    stiffness: float = 400.0   # N/m
    damping: float = 4.0       # N s/m


class ScriptedHand:
    def __init__(self, trajectory: Trajectory, impedance: HandImpedance | None = None) -> None:
        self.trajectory = trajectory
        self.impedance = impedance or HandImpedance()

    def force(self, t: float, x: Vec, v: Vec) -> Vec:
        """Force the hand applies to the handle at time t."""
        xd, vd = self.target(t)
        return self.force_towards(xd, vd, x, v)

    def target(self, t: float) -> tuple[Vec, Vec]:
        return self.trajectory.position(t), self.trajectory.velocity(t)

    def force_towards(self, xd: Vec, vd: Vec, x: Vec, v: Vec) -> Vec:
        k, b = self.impedance.stiffness, self.impedance.damping
        return k * (xd - x) + b * (vd - v)
