"""Command line: run the emulated board on a CAN bus.

    python -m hapticsim.emulator --bus socketcand://127.0.0.1:PORT/can0 --scenario press-slide
    python -m hapticsim.emulator --interface socketcan --channel can0 --profile fd --scenario cut
    python -m hapticsim.emulator --bus virtual://demo --self-host --scenario press --duration 3 --clock virtual

--bus URL forms: socketcand://HOST:PORT/CHANNEL (the project's virtual bus or a real socketcand; CAN FD
through the hapticsim_vbus python-can plugin when --profile fd, classic frames through python-can's
socketcand interface when --profile classic), virtual://CHANNEL (python-can's in-process bus, for
--self-host demos). Only loopback hosts are accepted (project rule) unless --allow-remote.
--self-host adds the small host stub on a second connection to the same channel: handshake, heartbeat,
and a patch under the scenario's contact point, so the emulator can be watched without the host.
The status line goes to stderr; --log writes the CSV described in emulator.py.
A bus that does not answer within --connect-timeout is one line on stderr and exit status 1.
"""
from __future__ import annotations

import argparse
import ipaddress
import logging
import os
import socket
import sys
import threading
import time
from urllib.parse import urlparse

import can
import numpy as np

from hapticsim import cliargs

from .device import DeviceConfig
from .emulator import Emulator, open_log
from .hand import HandImpedance
from .patch_loop import Combine
from .scenarios import SCENARIOS, make_scenario


EXIT_CODES = ("0 the run ended, 1 the bus could not be opened (unreachable, refused the channel, silent: one "
              "line on stderr), 2 bad command line (one line on stderr)")


class BusUnavailable(Exception):
    """The bus named on the command line cannot be opened; the message names it and why."""


def probe_socketcand(host: str, port: int, timeout: float) -> None:
    """Connects and waits for the server's `< hi >` within timeout, then closes: python-can's socketcand client
    would otherwise retry a refused connection for 10 s and wait without limit for a silent server."""
    try:
        with socket.create_connection((host, port), timeout=timeout) as s:
            greeting = s.recv(64)
    except OSError as exc:
        raise BusUnavailable(f"socketcand {host}:{port}: {exc}") from None
    if not greeting.startswith(b"< hi >"):
        raise BusUnavailable(f"socketcand {host}:{port}: expected the greeting '< hi >', got {greeting[:32]!r}")


def parse_bus(url: str, profile: str, allow_remote: bool = False, connect_timeout: float = 5.0) -> can.BusABC:
    """Opens the bus of a --bus URL; SystemExit for a malformed URL, BusUnavailable when it cannot be opened."""
    u = urlparse(url)
    if u.scheme == "virtual":
        return can.Bus(interface="virtual", channel=u.netloc or u.path.strip("/") or "hapticsim")
    if u.scheme != "socketcand":
        raise SystemExit(f"--bus {url!r}: expected socketcand://HOST:PORT/CHANNEL or virtual://CHANNEL")
    host, port, channel = u.hostname, u.port, u.path.strip("/")
    if not host or not port or not channel:
        raise SystemExit(f"--bus {url!r}: expected socketcand://HOST:PORT/CHANNEL (host, port and channel)")
    if not allow_remote:
        try:
            loop = ipaddress.ip_address(host).is_loopback
        except ValueError:
            loop = host == "localhost"
        if not loop:
            raise SystemExit(f"--bus host {host!r}: only loopback hosts unless --allow-remote")
    try:
        if profile == "fd":
            return can.Bus(interface="hapticsim_vbus", host=host, port=port, channel=channel,
                           connect_timeout=connect_timeout)
        probe_socketcand(host, port, connect_timeout)
        return can.Bus(interface="socketcand", host=host, port=port, channel=channel)
    except (can.CanError, OSError, BusUnavailable) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        where = f"{host}:{port}"
        raise BusUnavailable(reason if where in reason else f"{where}: {reason}") from None


def build_parser() -> argparse.ArgumentParser:
    ap = cliargs.Parser(prog="emulator", description="Emulated haptic actuator board on a CAN bus.",
                        epilog=__doc__, exit_codes=EXIT_CODES)
    ap.add_argument("--bus", help="socketcand://HOST:PORT/CHANNEL or virtual://CHANNEL")
    ap.add_argument("--interface", help="any python-can interface (with --channel), e.g. socketcan")
    ap.add_argument("--channel", help="python-can channel for --interface")
    ap.add_argument("--profile", choices=("fd", "classic"), default="fd", help="CAN profile")
    ap.add_argument("--scenario", choices=sorted(SCENARIOS), default="press-slide", help="hand script")
    ap.add_argument("--contact-point", default="0.02,0.02,0.0",
                    help="x,y,z (m) of the tissue surface point the scenario presses (default 0.02,0.02,0)")
    ap.add_argument("--tool", choices=("hand", "script"), default="hand",
                    help="hand: scripted hand + mechanism in closed loop; script: ideal tool on the path")
    ap.add_argument("--hand-stiffness", type=cliargs.number(0, 1e6, unit="N/m"), default=400.0,
                    help="hand impedance stiffness (N/m, 0..1e6)")
    ap.add_argument("--hand-damping", type=cliargs.number(0, 1e4, unit="N s/m"), default=4.0,
                    help="hand impedance damping (N s/m, 0..1e4)")
    ap.add_argument("--clock", choices=("real", "virtual", "bus", "command"), default="real",
                    help="command: lock-step, ticks run only on the host's `command step`")
    ap.add_argument("--loop-rate", type=cliargs.number(1, 100000, integer=True, unit="Hz"), default=1000,
                    help="fast-loop rate (Hz, 1..100000)")
    ap.add_argument("--duration", type=cliargs.number(0, 1e6, lo_open=True, unit="s"), default=None,
                    help="emulator seconds, > 0 (default: the scenario's)")
    ap.add_argument("--repeat", action="store_true", help="run until interrupted (scenario restarts are not modelled)")
    ap.add_argument("--combine", choices=[c.name.lower() for c in Combine], help="force weighting of 3 nodes")
    ap.add_argument("--log", help="CSV log file ('-' for stdout)")
    ap.add_argument("--log-level", default="WARNING", choices=("DEBUG", "INFO", "WARNING", "ERROR"),
                    type=str.upper, help="Python logging level")
    ap.add_argument("--self-host", action="store_true", help="also run the small host stub on the same channel")
    ap.add_argument("--allow-remote", action="store_true", help="accept a --bus host that is not loopback")
    ap.add_argument("--connect-timeout", type=cliargs.number(0, 600, lo_open=True, unit="s"), default=5.0,
                    help="s to wait for the bus to accept the connection and answer the handshake")
    ap.add_argument("--no-status", action="store_true", help="no live status line")
    ap.add_argument("--live-hand", type=cliargs.number(0, 65535, integer=True), default=None, metavar="PORT",
                    help="the hand follows live targets from UDP 127.0.0.1:PORT (0: a free port) once the first "
                         "arrives (hapticsim.viewer's virtual instrument); the script until then")
    ap.add_argument("--live-wait", action="store_true",
                    help="with --live-hand: hold the script's start point until the first target")
    return ap


def _self_host(bus: can.BusABC, profile: str, contact: np.ndarray, stop: threading.Event, rate_hz: float) -> None:
    from .host_stub import HostStub
    from .patch import grid_patch

    host = HostStub(bus, profile)
    patch = grid_patch()
    origin = contact - patch.homes[patch.faces[patch.contact_face]].mean(axis=0)
    host.identity_request()
    host.heartbeat()
    host.download(patch, origin)
    period = 1.0 / rate_hz
    while not stop.is_set():
        host.heartbeat()
        host.poll()
        host.received.clear()
        stop.wait(period)


def main(argv: list[str] | None = None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    logging.basicConfig(level=getattr(logging, args.log_level, logging.WARNING),
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    try:
        contact = np.array([float(v) for v in args.contact_point.split(",")], dtype=np.float64)
        if contact.shape != (3,) or not np.all(np.isfinite(contact)):
            raise ValueError
    except ValueError:
        print(f"emulator: --contact-point {args.contact_point!r}: expected three finite numbers x,y,z",
              file=sys.stderr)
        return 2
    if not args.bus and not args.interface:
        print("emulator: give --bus URL or --interface NAME --channel CH (see --help)", file=sys.stderr)
        return 2

    def open_bus() -> can.BusABC:
        if args.bus:
            return parse_bus(args.bus, args.profile, args.allow_remote, args.connect_timeout)
        try:
            return can.Bus(interface=args.interface, channel=args.channel, fd=args.profile == "fd")
        except (can.CanError, OSError, ValueError) as exc:
            raise BusUnavailable(f"--interface {args.interface} --channel {args.channel}: {exc}") from None

    try:
        log_file = open_log(args.log)
    except OSError as exc:
        print(f"emulator: --log {args.log}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    try:
        bus = open_bus()
    except SystemExit as exc:  # a malformed --bus URL
        print(f"emulator: {exc}", file=sys.stderr)
        return 2
    except BusUnavailable as exc:
        print(f"emulator: bus: {exc} (--connect-timeout {args.connect_timeout:g} s)", file=sys.stderr)
        return 1
    trajectory = make_scenario(args.scenario, contact)
    if args.live_hand is not None:
        from .live_hand import LiveTrajectory, open_live_socket
        from .mechanism import MechanismParams

        try:
            live_sock = open_live_socket(args.live_hand)
        except OSError as exc:
            bus.shutdown()
            print(f"emulator: --live-hand {args.live_hand}: {exc.strerror or exc}", file=sys.stderr)
            return 2
        # The targets stay inside the mechanism's travel about where the script starts (its origin).
        trajectory = LiveTrajectory(trajectory, live_sock, trajectory.position(0.0), MechanismParams().travel_m,
                                    wait=args.live_wait)
        print(f"emulator: live hand targets on udp 127.0.0.1:{live_sock.getsockname()[1]}", file=sys.stderr,
              flush=True)
    cfg = DeviceConfig(loop_rate_hz=args.loop_rate,
                       combine=Combine[args.combine.upper()] if args.combine else None,
                       lockstep=args.clock == "command")
    emu = Emulator(bus, trajectory, cfg, tool=args.tool, profile=args.profile,
                   impedance=HandImpedance(args.hand_stiffness, args.hand_damping), log_file=log_file)
    stop = threading.Event()
    helper = None
    host_bus = None
    if args.self_host:
        try:
            host_bus = open_bus()
        except BusUnavailable as exc:
            bus.shutdown()
            print(f"emulator: bus (host stub): {exc}", file=sys.stderr)
            return 1
        if args.clock == "real":
            helper = threading.Thread(target=_self_host, args=(host_bus, args.profile, contact, stop, 20.0),
                                      daemon=True)
            helper.start()
            time.sleep(0.05)
    duration = None if args.repeat else (args.duration if args.duration is not None else trajectory.end_time)
    status = None if args.no_status else sys.stderr
    try:
        if args.self_host and args.clock != "real":
            # Lock-step: the stub speaks between ticks, in emulator time (50 ms heartbeat).
            from .host_stub import HostStub
            from .patch import grid_patch
            assert host_bus is not None
            host = HostStub(host_bus, args.profile)
            patch = grid_patch()
            origin = contact - patch.homes[patch.faces[patch.contact_face]].mean(axis=0)
            host.identity_request()
            host.heartbeat()
            host.download(patch, origin)
            ticks = int(round((duration or trajectory.end_time) / emu.dt))
            t0 = time.perf_counter()
            for k in range(ticks):
                if k % max(1, int(0.05 / emu.dt)) == 0:
                    host.heartbeat()
                    host.poll()
                    host.received.clear()
                emu.step()
                if status is not None and k % 100 == 0:
                    status.write("\r" + emu.device.status_line() + "   ")
            wall = time.perf_counter() - t0
            result = {"ticks": float(ticks), "wall_s": wall, "rate_hz": ticks / wall if wall > 0 else 0.0}
            if status is not None:
                status.write("\n")
        else:
            result = emu.run(duration, args.clock, status)
    finally:
        stop.set()
        if helper is not None:
            helper.join(timeout=1.0)
        if log_file is not None and log_file is not sys.stdout:
            log_file.flush()
            if args.log != "-":
                log_file.close()
        bus.shutdown()
        if host_bus is not None:
            host_bus.shutdown()
    summary = " ".join(f"{k}={v:.4g}" for k, v in result.items())
    print(f"emulator done: {summary} state={emu.device.state.name.lower()} faults=0x{int(emu.device.faults):04X}",
          file=sys.stderr)
    return 0


if __name__ == "__main__":
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    sys.exit(main())
