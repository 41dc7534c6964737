"""The browser viewer: serves the live 3D view of a run (or a recording's replay) and the virtual instrument.

    python -m hapticsim.viewer [--domain N] [--port P] [--host 127.0.0.1] [--hand-port UDP]
    python -m hapticsim.viewer --replay build/demo/run.jsonl

Prints `viewer: http://HOST:PORT/` and, when driving is on (--hand-port: the emulator's --live-hand port), the
drive URL with the run's token; the token is HAPTICSIM_VIEWER_TOKEN when set, else a fresh random one. Watching
needs nothing; driving needs the token. Binds loopback unless --allow-remote (lab network: README 'Viewer').
Runs until --seconds have passed or Ctrl-C.
"""
from __future__ import annotations

import ipaddress
import logging
import os
import secrets
import signal
import sys
import threading
from pathlib import Path

from hapticsim import cliargs

from .bridge import Bridge, BridgeThread, HandLink, Workspace, three_missing

EXIT_CODES = ("0 served until --seconds or Ctrl-C, 1 the port could not be bound, 2 bad command line or an "
              "unreadable recording (one line on stderr)")


def parse_vec(text: str, what: str) -> tuple[float, float, float]:
    try:
        v = tuple(float(s) for s in text.split(","))
        if len(v) != 3 or not all(abs(x) < 1e3 for x in v):
            raise ValueError
    except ValueError:
        raise SystemExit(f"viewer: {what} {text!r}: expected three finite numbers x,y,z (m)") from None
    return (v[0], v[1], v[2])


def main(argv: list[str] | None = None) -> int:
    ap = cliargs.Parser(prog="hapticsim.viewer", description=__doc__.split("\n\n")[0], epilog=__doc__,
                        exit_codes=EXIT_CODES)
    ap.add_argument("--domain", type=cliargs.number(0, 230, integer=True), default=0, help="DDS domain id")
    ap.add_argument("--config", type=Path, default=None, help="Cyclone DDS XML (default: loopback only)")
    ap.add_argument("--replay", type=Path, default=None, help="a recording (run.jsonl) to replay instead of DDS")
    ap.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1)")
    ap.add_argument("--port", type=cliargs.number(0, 65535, integer=True), default=8765,
                    help="HTTP/WebSocket port (0: a free one), default 8765")
    ap.add_argument("--allow-remote", action="store_true", help="accept a --host that is not loopback")
    ap.add_argument("--fps", type=cliargs.number(1, 240, unit="Hz"), default=60.0, help="frames per second sent")
    ap.add_argument("--hand-port", type=cliargs.number(1, 65535, integer=True), default=None,
                    help="the emulator's live-hand UDP port on 127.0.0.1: enables driving")
    ap.add_argument("--workspace", default="0,0,0.01", help="x,y,z (m): centre of the box hand targets stay in")
    ap.add_argument("--workspace-half", type=cliargs.number(0.001, 1.0, unit="m"), default=0.05,
                    help="half width of that box (m), default 0.05")
    ap.add_argument("--seconds", type=cliargs.number(0, 1e7, lo_open=True, unit="s"), default=None,
                    help="serve this long (default: until Ctrl-C)")
    ap.add_argument("--log-level", default="INFO", type=str.upper, choices=("DEBUG", "INFO", "WARNING", "ERROR"))
    args = ap.parse_args(argv)
    logging.basicConfig(level=getattr(logging, args.log_level), format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    logging.getLogger("websockets").setLevel(logging.WARNING)
    try:
        loop = ipaddress.ip_address(args.host).is_loopback
    except ValueError:
        loop = args.host == "localhost"
    if not loop and not args.allow_remote:
        print(f"viewer: --host {args.host}: only loopback addresses unless --allow-remote", file=sys.stderr)
        return 2
    try:
        centre = parse_vec(args.workspace, "--workspace")
    except SystemExit as exc:
        print(exc, file=sys.stderr)
        return 2
    missing = three_missing()
    if missing:
        print(f"viewer: warning: {missing}", file=sys.stderr)
    token = os.environ.get("HAPTICSIM_VIEWER_TOKEN") or secrets.token_urlsafe(12)
    hand = HandLink(args.hand_port, Workspace(centre, args.workspace_half)) if args.hand_port else None
    source = None
    if args.replay is not None:
        from hapticsim.dds.record_format import RecordingError

        from .replay import Recording
        try:
            bridge = Bridge(recording=Recording(args.replay), token=token, hand=hand, fps=args.fps)
        except (OSError, RecordingError) as exc:
            print(f"viewer: --replay {args.replay}: {getattr(exc, 'strerror', None) or exc}", file=sys.stderr)
            return 2
    else:
        from .dds_source import DdsSource
        from .scene import Scene

        scene = Scene()
        source = DdsSource(scene, args.domain, args.config).start()
        bridge = Bridge(scene=scene, token=token, hand=hand, fps=args.fps)
    try:
        server = BridgeThread(bridge, args.host, args.port)
    except OSError as exc:
        print(f"viewer: cannot serve on {args.host}:{args.port}: {exc.strerror or exc}", file=sys.stderr)
        if source is not None:
            source.stop()
        return 1
    shown = f"[{args.host}]" if ":" in args.host else args.host
    url = f"http://{shown}:{server.port}/"
    print(f"viewer: {url}", flush=True)
    if hand is not None:
        print(f"viewer: drive the instrument: {url}#token={token}", flush=True)
    done = threading.Event()

    def on_signal(_sig: int, _frm: object) -> None:
        done.set()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    done.wait(args.seconds)
    server.stop()
    if source is not None:
        source.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())
