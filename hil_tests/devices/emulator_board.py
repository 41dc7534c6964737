"""The emulator as a device under test: the Python board (hapticsim.emulator) on the virtual bus, real time.

    python -m hil_tests.devices.emulator_board --bus-port PORT --channel can0

The tool is an ideal position-controlled instrument (the emulator's `tool="script"` mode) moved by a bench
"robot hand" that reads motion commands on stdin, one per line, in device time:

    move X Y Z SECONDS     straight line from the current point (minimum-jerk profile)
    quit

Why stdin: on a real bench an external actuator moves the instrument; the host under test never sets the tool
position through the protocol, so the motion channel must be outside the bus. The board itself is unchanged:
the protocol, the state machine, the safety stage and the 1 kHz loop are the emulator's own.
Prints `DEVICE_READY` on stdout once it is connected to the bus.
"""
from __future__ import annotations

import argparse
import os
import queue
import sys
import threading

import can
import numpy as np

from hapticsim.emulator.device import DeviceConfig
from hapticsim.emulator.emulator import Emulator
from hapticsim.emulator.hand import Trajectory
from hapticsim.emulator.timebase import RealTimeClock


class CommandedPath:
    """A trajectory the bench extends while the board runs: each `move` starts where the tool is now."""

    def __init__(self, start: np.ndarray) -> None:
        self.traj = Trajectory.start_at(start)
        self.lock = threading.Lock()

    def position(self, t: float) -> np.ndarray:
        with self.lock:
            return self.traj.position(min(t, self.traj.end_time))

    @property
    def end_time(self) -> float:
        return float("inf")

    def move(self, now: float, to: np.ndarray, duration: float) -> None:
        with self.lock:
            here = self.traj.position(min(now, self.traj.end_time))
            if now > self.traj.end_time:
                self.traj.hold(now - self.traj.end_time, "wait")
            else:
                # A new command pre-empts the rest of the previous one: re-start from the current point.
                self.traj = Trajectory.start_at(here).hold(now, "wait") if now > 0 else Trajectory.start_at(here)
            self.traj.move(to, max(duration, 1e-3), "bench")


def _read_commands(q: "queue.Queue[str]") -> None:
    for line in sys.stdin:
        q.put(line.strip())
    q.put("quit")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bus-port", type=int, required=True)
    ap.add_argument("--channel", default="can0")
    ap.add_argument("--start", default="0,0,0.01", help="x,y,z (m) of the tool at power-up")
    ap.add_argument("--loop-rate", type=int, default=1000)
    args = ap.parse_args(argv)
    start = np.array([float(v) for v in args.start.split(",")], dtype=np.float64)
    bus = can.Bus(interface="hapticsim_vbus", host="127.0.0.1", port=args.bus_port, channel=args.channel)
    path = CommandedPath(start)
    emu = Emulator(bus, path, DeviceConfig(loop_rate_hz=args.loop_rate), tool="script", profile="fd")  # type: ignore[arg-type]
    cmds: "queue.Queue[str]" = queue.Queue()
    threading.Thread(target=_read_commands, args=(cmds,), daemon=True).start()
    clock = RealTimeClock(emu.dt)
    print("DEVICE_READY", flush=True)
    try:
        while True:
            while not cmds.empty():
                c = cmds.get_nowait().split()
                if not c:
                    continue
                if c[0] == "quit":
                    return 0
                if c[0] == "move" and len(c) == 5:
                    path.move(emu.t, np.array([float(v) for v in c[1:4]]), float(c[4]))
                else:
                    print(f"bench command {' '.join(c)!r}: expected 'move X Y Z SECONDS' or 'quit'",
                          file=sys.stderr, flush=True)
            clock.wait_next()
            emu.step()
    finally:
        s = clock.stats.summary()
        print(f"DEVICE_DONE ticks={int(s['ticks'])} missed={int(s['missed'])} p99_us={s['p99_us']:.0f}",
              file=sys.stderr, flush=True)
        bus.shutdown()


if __name__ == "__main__":
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    sys.exit(main())
