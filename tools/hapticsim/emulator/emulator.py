"""The emulator at run time: device + protocol link + (hand and mechanism, or a scripted tool) + clock + log.

One `step()` is one board tick:
  1. drain the bus into the device (never blocks),
  2. read the tool point: the mechanism's quantised encoders (closed loop with the scripted hand), or
     the trajectory itself (`tool="script"`, an ideal position-controlled tool, for cross-checks where
     the firmware must see exactly the same tool path),
  3. device.tick(): patch loop, safety, streams,
  4. integrate the mechanism under the commanded force and the hand,
  5. send what the device queued, write a log row.

Log file (CSV, one row per tick, header line first) -- the columns the plotting tools read:
  t, tick, state, target_x, target_y, target_z, pos_x, pos_y, pos_z, meas_x, meas_y, meas_z,
  force_x, force_y, force_z, normal_force, in_contact, face, patch_id, faults
SI units (s, m, N); state is the board_state value; face is -1 when not in contact.
"""
from __future__ import annotations

import gc
import io
import logging
import math
import sys
import time
from typing import TextIO

import can
import numpy as np

from .closed_loop import ClosedLoop
from .device import Device, DeviceConfig
from .hand import HandImpedance, ScriptedHand, Trajectory
from .link import BusLink
from .mechanism import CartesianMechanism, MechanismParams
from .timebase import RealTimeClock, VirtualClock

log = logging.getLogger("hapticsim.emulator")

LOG_COLUMNS = ("t,tick,state,target_x,target_y,target_z,pos_x,pos_y,pos_z,meas_x,meas_y,meas_z,"
               "force_x,force_y,force_z,normal_force,in_contact,face,patch_id,faults")


class Emulator:
    def __init__(self, bus: can.BusABC, trajectory: Trajectory, config: DeviceConfig | None = None,
                 tool: str = "hand", profile: str = "fd", impedance: HandImpedance | None = None,
                 mechanism: MechanismParams | None = None, substeps: int = 4,
                 log_file: TextIO | None = None) -> None:
        if tool not in ("hand", "script"):
            raise ValueError(f"tool {tool!r}: expected 'hand' (closed loop) or 'script' (ideal tool)")
        self.device = Device(config)
        self.link = BusLink(bus, self.device, profile)
        self.trajectory = trajectory
        self.tool = tool
        self.dt = self.device.dt
        if mechanism is None:
            # Centre the workspace (and its end stops) on where the script starts.
            mechanism = MechanismParams(origin_m=trajectory.position(0.0))
        self.mech = CartesianMechanism(mechanism, x0=trajectory.position(0.0))
        self.hand = ScriptedHand(trajectory, impedance)
        # At run time only the log keeps history: the closed loop records no trace.
        self.closed = ClosedLoop(self._board_fn, self.hand, self.mech, self.dt, substeps, record=False)
        self.t = 0.0
        self.log_file = log_file
        self._in_contact = False
        self._face = -1
        if log_file is not None:
            log_file.write(LOG_COLUMNS + "\n")

    def _board_fn(self, tool_point: np.ndarray) -> np.ndarray:
        # A live hand (live_hand.LiveTrajectory) carries the instrument's buttons (bit 0: the jaws closed) and
        # its jaw opening angle.
        r = self.device.tick(tool_point, int(getattr(self.trajectory, "buttons", 0)),
                             float(getattr(self.trajectory, "jaw", 0.0)))
        self._in_contact = r.in_contact
        self._face = self.device.loop.face if (self.device.loop is not None and r.in_contact) else -1
        return r.force.astype(np.float64)

    def step(self, poll: bool = True) -> None:
        """One tick. poll=False when the caller already fed the frames (bus-clock mode)."""
        if poll:
            self.link.poll()
        if self.tool == "hand":
            self.closed.step()
            self.t = self.closed.t
            pos, meas = self.mech.position(), self.closed.last_measured
        else:
            self.t += self.dt
            pos = meas = self.trajectory.position(self.t)
            self._board_fn(meas)
        self.link.flush()
        if self.log_file is not None:
            d = self.device
            tg = self.trajectory.position(self.t)
            f = d.last_force
            self.log_file.write(
                f"{self.t:.6f},{d.tick_count},{int(d.state)},{tg[0]:.7f},{tg[1]:.7f},{tg[2]:.7f},"
                f"{pos[0]:.7f},{pos[1]:.7f},{pos[2]:.7f},{meas[0]:.7f},{meas[1]:.7f},{meas[2]:.7f},"
                f"{f[0]:.5f},{f[1]:.5f},{f[2]:.5f},{d.last_normal:.5f},{int(self._in_contact)},{self._face},"
                f"{d.patch_id},{int(d.faults)}\n")

    def step_n(self, n: int) -> None:
        """Lock-step virtual time: n ticks at once, no waiting (deterministic tests)."""
        for _ in range(n):
            self.step()

    def run(self, duration: float | None, clock: str = "real", status: TextIO | None = None,
            status_period: float = 0.1, bus_idle_s: float | None = None) -> dict[str, float]:
        """Runs for `duration` seconds of emulator time (None: until interrupted).

        clock="real": a 1 kHz (loop rate) loop against the wall clock, jitter recorded.
        clock="virtual": as fast as possible in lock-step virtual time.
        clock="bus": lock-step to the bus clock: the emulator only advances up to the timestamp of the
        newest frame received, so a host (or a virtual bus) that controls time controls the emulator.
        clock="command": lock-step to the host's `command step`: ticks run only while a step is owed
        (the device must be built with DeviceConfig(lockstep=True)); `duration` still bounds the run.
        `bus_idle_s`: with the bus clock, stop after this much wall time without a frame (None: wait).
        """
        rt = RealTimeClock(self.dt) if clock == "real" else None
        vc = VirtualClock(self.dt)
        ticks = None if duration is None else int(round(duration / self.dt))
        n = 0
        t_wall0 = time.perf_counter()
        next_status = 0.0
        bus_t0: float | None = None
        last_frame = time.perf_counter()
        if rt is not None:
            # Everything built so far is long-lived: freeze it out of the collector, so the cyclic GC's
            # occasional full pass over the heap (milliseconds) does not land inside a 1 ms tick.
            gc.collect()
            gc.freeze()
        try:
            while ticks is None or n < ticks:
                if clock == "command":
                    if self.device.steps_remaining == 0:
                        m = self.link.bus.recv(timeout=0.05)
                        if m is None:
                            if bus_idle_s is not None and time.perf_counter() - last_frame > bus_idle_s:
                                break
                            continue
                        last_frame = time.perf_counter()
                        self.link.stats.rx_frames += 1
                        self.link.feed(m.arbitration_id, bytes(m.data), float(m.timestamp or 0.0))
                        self.link.flush()  # replies to commands that take no ticks
                        continue
                    self.step()
                    n += 1
                elif clock == "bus":
                    m = self.link.bus.recv(timeout=0.05)
                    if m is None:
                        if bus_idle_s is not None and time.perf_counter() - last_frame > bus_idle_s:
                            break
                        continue
                    last_frame = time.perf_counter()
                    ts = float(m.timestamp or 0.0)
                    bus_t0 = ts if bus_t0 is None else bus_t0
                    self.link.stats.rx_frames += 1
                    self.link.feed(m.arbitration_id, bytes(m.data), ts)
                    due = vc.advance_to(ts - bus_t0)
                    for _ in range(due if ticks is None else min(due, ticks - n)):
                        vc.wait_next()
                        self.step(poll=False)
                        n += 1
                else:
                    if rt is not None:
                        rt.wait_next()
                    self.step()
                    n += 1
                if status is not None and self.t >= next_status:
                    next_status = self.t + status_period
                    extra = ""
                    if rt is not None and rt.stats.ticks:
                        s = rt.stats.summary(last=1000)
                        extra = f" jitter p99={s['p99_us']:.0f}us missed={int(s['missed'])}"
                    status.write("\r" + self.device.status_line() + extra + "   ")
                    status.flush()
        except KeyboardInterrupt:
            pass
        wall = time.perf_counter() - t_wall0
        out = {"ticks": float(n), "wall_s": wall, "rate_hz": n / wall if wall > 0 else math.inf}
        if rt is not None:
            out.update({f"jitter_{k}": v for k, v in rt.stats.summary().items()})
        if status is not None:
            status.write("\n")
        return out


def open_log(path: str | None) -> TextIO | None:
    if path is None:
        return None
    if path == "-":
        return io.TextIOWrapper(sys.stdout.buffer, write_through=True)
    return open(path, "w", buffering=1 << 16, encoding="utf-8")
