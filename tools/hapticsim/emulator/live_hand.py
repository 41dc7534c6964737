"""Live hand targets: the hand follows targets sent over a loopback UDP socket instead of its script.

The viewer's bridge (hapticsim.viewer) sends one JSON datagram per target:

    {"p": [x, y, z], "jaw": 0.0..1.0, "buttons": 0..15}      (jaw: the closing fraction, 1 = closed)

A `LiveTrajectory` stands in for the scripted `Trajectory`: until the first target arrives it is the script;
from then on its position is the newest target, so the hand's impedance, the mechanism and the board stay in
the loop and what moves is still the emulated device over the protocol. Every target is checked here too
(the bridge already checks): non-finite or malformed datagrams are dropped and counted, positions are clamped
to the mechanism's travel, and the followed point moves toward the target at most `max_speed` m/s, so a
sender can never make the hand jump. The jaws likewise: the jaw angle (`jaw`, rad, what the tool state reports
in its `jaw` field; 0 before the first target, as for a tool without jaws) follows the target's closing
fraction at most `max_jaw_speed` rad/s from fully open, JAW_MAX_RAD; button bit 0 is set while the jaws are
more than half closed.
"""
from __future__ import annotations

import json
import logging
import math
import socket

import numpy as np
import numpy.typing as npt

from .hand import Trajectory

log = logging.getLogger("hapticsim.emulator.live")

Vec = npt.NDArray[np.float64]

JAW_MAX_RAD = 0.6  # jaw fully open; the datagram's jaw 0..1 is the closing fraction


class LiveTrajectory(Trajectory):
    """The script until a live target arrives, then the newest target reached at a bounded speed."""

    def __init__(self, script: Trajectory, sock: socket.socket, centre: Vec, half_width: float,
                 max_speed: float = 0.25, wait: bool = False, max_jaw_speed: float = 4 * JAW_MAX_RAD) -> None:
        super().__init__(script.segments, script.tremor_amplitude_m, script.tremor_hz, script.jerks)
        self.script = script
        self.sock = sock
        self.sock.setblocking(False)
        self.lo = np.asarray(centre, dtype=np.float64) - half_width
        self.hi = np.asarray(centre, dtype=np.float64) + half_width
        self.max_speed = max_speed
        self.wait = wait         # before the first target: hold the script's start instead of following it
        self.live = False
        self.goal = np.zeros(3)
        self.point = np.zeros(3)
        self.max_jaw_speed = max_jaw_speed
        self.jaw = 0.0           # rad, the jaw opening angle followed (reported in the tool state)
        self.jaw_goal = JAW_MAX_RAD  # rad, the angle the newest target asks for
        self.target_buttons = 0  # the button bits of the newest target
        self.buttons = 0         # the tool flags' button bits; bit 0 is set while the jaws are closed
        self.received = 0
        self.rejected = 0
        self._t = -math.inf

    def _poll(self) -> None:
        while True:
            try:
                data = self.sock.recv(2048)
            except (BlockingIOError, InterruptedError):
                return
            except OSError as exc:
                log.warning("live hand socket: %s", exc)
                return
            self._accept(data)

    def _accept(self, data: bytes) -> None:
        try:
            msg = json.loads(data)
            p = np.array([float(v) for v in msg["p"]], dtype=np.float64)
            jaw = float(msg.get("jaw", 0.0))
            buttons = int(msg.get("buttons", 0))
            if p.shape != (3,) or not (np.all(np.isfinite(p)) and math.isfinite(jaw)):
                raise ValueError("non-finite or not three numbers")
        except (ValueError, TypeError, KeyError, AttributeError) as exc:
            self.rejected += 1
            log.warning("live hand: dropped a datagram (%s)", exc)
            return
        self.received += 1
        self.goal = np.clip(p, self.lo, self.hi)
        closing = min(max(jaw, 0.0), 1.0)
        self.jaw_goal = JAW_MAX_RAD * (1.0 - closing)
        self.target_buttons = buttons & 0x0F
        if not self.live:
            self.live = True
            self.jaw = JAW_MAX_RAD
            t = self._t if math.isfinite(self._t) and not self.wait else 0.0
            self.point = np.clip(self.script.position(t), self.lo, self.hi)

    def _advance(self, t: float) -> None:
        if t <= self._t:
            return
        dt = 0.0 if not math.isfinite(self._t) else t - self._t
        self._t = t
        self._poll()
        if self.live:
            step = self.goal - self.point
            dist = float(np.linalg.norm(step))
            reach = self.max_speed * dt
            self.point = self.goal.copy() if dist <= reach else self.point + step * (reach / dist)
            turn = self.max_jaw_speed * dt
            self.jaw = min(max(self.jaw_goal, self.jaw - turn), self.jaw + turn)
            self.buttons = self.target_buttons | (1 if self.jaw <= 0.5 * JAW_MAX_RAD else 0)

    def position(self, t: float) -> Vec:
        self._advance(t)
        if self.live:
            return self.point.copy()
        return self.script.position(0.0 if self.wait else t)


def open_live_socket(port: int) -> socket.socket:
    """The loopback UDP socket the live targets arrive on (port 0: a free one)."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", port))
    return s
