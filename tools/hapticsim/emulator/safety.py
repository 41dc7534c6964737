"""The board's safety layer, in the firmware's order, on float32 like the board.

Every force command passes, once per tick:
  1. finite guard  - a NaN/Inf request becomes zero and is counted (the board latches a fault);
  2. magnitude clamp - |F| <= max_force, the direction kept (a per-axis clamp would bend the force);
  3. slew limit    - |F(k) - F(k-1)| <= max_slew * dt, on the vector difference;
  4. enable factor - the watchdog ramp in [0, 1] multiplies the result, AFTER the slew limit, so the
                     bound "force reaches zero within ramp_ticks" holds whatever the slew rate;
  5. final guard   - anything non-finite after the arithmetic is zeroed.
The watchdog latches (the moteus pattern): once the host has been silent for timeout ticks the enable
ramps to zero and stays there until the host re-arms; host traffic alone does not bring force back.
Time is counted in ticks, so tests are exact and need no clock.
"""
from __future__ import annotations

from dataclasses import dataclass
import math
from enum import IntEnum

import numpy as np
import numpy.typing as npt

F32 = np.float32


def clamp_magnitude(f: npt.NDArray[np.float32], max_n: float) -> npt.NDArray[np.float32]:
    """f scaled to length max_n when longer; zero for a non-positive or non-finite limit."""
    if not (np.isfinite(max_n) and max_n > 0.0):
        return np.zeros(3, dtype=F32)
    a = float(np.max(np.abs(f)))
    if not a > 0.0:
        return np.zeros(3, dtype=F32)
    u = (f / F32(a)).astype(F32)  # pre-scaled so |f|^2 cannot overflow near FLT_MAX
    nu = float(np.sqrt(np.dot(u.astype(np.float64), u.astype(np.float64))))
    if a <= max_n / nu:
        return f.astype(F32)
    return (u * F32(max_n / nu)).astype(F32)


class WatchdogStatus(IntEnum):
    DISARMED = 0
    ARMED = 1
    EXPIRED = 2


class HostWatchdog:
    """Latching watchdog on host traffic, counted in fast-loop ticks. Enable is an integer ramp level
    so it reaches exactly zero after ramp_ticks."""

    def __init__(self, timeout_ticks: int, ramp_ticks: int) -> None:
        self.level = 0
        self.ramp_ticks = 1
        self.configure(timeout_ticks, ramp_ticks)
        self.silent = 0
        self.status = WatchdogStatus.DISARMED
        self.expiries = 0

    def configure(self, timeout_ticks: int, ramp_ticks: int) -> None:
        new_ramp = max(1, int(ramp_ticks))
        self.level = self.level * new_ramp // self.ramp_ticks  # keep the fraction, rounded towards less force
        self.ramp_ticks = new_ramp
        self.timeout_ticks = max(1, int(timeout_ticks))  # cannot be configured off

    def arm(self) -> None:
        self.status = WatchdogStatus.ARMED
        self.silent = 0

    def disarm(self) -> None:
        self.status = WatchdogStatus.DISARMED

    def feed(self) -> None:
        if self.status == WatchdogStatus.ARMED:
            self.silent = 0

    def tick(self) -> bool:
        """Once per tick; True on the tick it expires."""
        expired = False
        if self.status == WatchdogStatus.ARMED:
            self.silent = min(self.silent + 1, self.timeout_ticks)
            if self.silent >= self.timeout_ticks:
                self.status = WatchdogStatus.EXPIRED
                self.expiries += 1
                expired = True
        if self.status == WatchdogStatus.ARMED:
            self.level = min(self.level + 1, self.ramp_ticks)
        elif self.level > 0:
            self.level -= 1
        return expired

    @property
    def enable(self) -> float:
        return self.level / self.ramp_ticks


@dataclass
class OutputLimits:
    max_force_n: float = 5.0
    max_slew_n_per_s: float = 500.0
    tick_period_s: float = 1e-3


@dataclass
class OutputResult:
    force: npt.NDArray[np.float32]
    rejected_non_finite: bool
    clamped: bool
    slew_limited: bool


class OutputStage:
    """Steps 1-5 above on one 3-vector. Plain floats, rounded to float32 at each stage boundary like
    the board's registers: three-element numpy arithmetic costs more in call overhead than the maths."""

    def __init__(self, limits: OutputLimits) -> None:
        self.limits = limits
        self.slew_out = (0.0, 0.0, 0.0)
        self.last = np.zeros(3, dtype=F32)
        self.non_finite = 0

    def step(self, requested: npt.ArrayLike, enable: float) -> OutputResult:
        lim = self.limits
        rx, ry, rz = (float(v) for v in requested)  # type: ignore[union-attr]
        rejected = not (math.isfinite(rx) and math.isfinite(ry) and math.isfinite(rz))
        if rejected:
            self.non_finite += 1
            rx = ry = rz = 0.0
        c = _clamp3(rx, ry, rz, lim.max_force_n)
        clamped = c != (rx, ry, rz)
        sx, sy, sz = self.slew_out
        d = _clamp3(c[0] - sx, c[1] - sy, c[2] - sz, lim.max_slew_n_per_s * lim.tick_period_s)
        s = (_f32(sx + d[0]), _f32(sy + d[1]), _f32(sz + d[2]))
        slewed = s != tuple(_f32(v) for v in c)
        self.slew_out = s
        e = enable if (math.isfinite(enable) and 0.0 <= enable <= 1.0) else 0.0
        out = np.array([s[0] * e, s[1] * e, s[2] * e], dtype=F32)
        if not np.all(np.isfinite(out)):
            out = np.zeros(3, dtype=F32)
        self.last = out
        return OutputResult(out, rejected, clamped, slewed)

    def trip(self) -> None:
        """Immediate zero (faults), bypassing the slew limit; the next step ramps up from zero."""
        self.slew_out = (0.0, 0.0, 0.0)
        self.last = np.zeros(3, dtype=F32)


def commanded_normal(commanded: npt.ArrayLike, requested: npt.ArrayLike, requested_normal: float) -> float:
    """The normal component of a commanded force (the firmware's commanded_normal, output_stage.hpp): the
    request's normal component scaled by the safety stage's gain along the request,
    (commanded . requested) / |requested|^2. Exact when the stage scales the request (force limit, watchdog ramp,
    output off) and whenever the request lies along the face normal; 0 when nothing (below 1 uN) is requested."""
    cx, cy, cz = (float(v) for v in commanded)  # type: ignore[union-attr]
    rx, ry, rz = (float(v) for v in requested)  # type: ignore[union-attr]
    rr = rx * rx + ry * ry + rz * rz
    return requested_normal * ((cx * rx + cy * ry + cz * rz) / rr) if rr > 1e-12 else 0.0


def _f32(x: float) -> float:
    return float(F32(x))


def _clamp3(x: float, y: float, z: float, max_n: float) -> tuple[float, float, float]:
    """clamp_magnitude on floats: the vector scaled to max_n when longer, the direction kept."""
    if not (math.isfinite(max_n) and max_n > 0.0):
        return (0.0, 0.0, 0.0)
    a = max(abs(x), abs(y), abs(z))
    if not a > 0.0:
        return (0.0, 0.0, 0.0)
    ux, uy, uz = x / a, y / a, z / a   # pre-scaled so the square cannot overflow
    nu = math.sqrt(ux * ux + uy * uy + uz * uz)
    if a <= max_n / nu:
        return (x, y, z)
    k = max_n / nu
    return (ux * k, uy * k, uz * k)
