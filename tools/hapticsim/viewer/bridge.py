"""The viewer's bridge: serves the page and pushes the run to every page over a WebSocket.

One HTTP port: `/` the page, `/app/...` its scripts, `/vendor/three/...` three.js from the npm directory that
tools/setup fills (never a CDN), `/ws` the WebSocket (wire.py says what goes over it).

Every page has its own sender task and a mailbox of one frame: a display-rate tick encodes the newest positions
once and puts them in every mailbox, replacing a frame the page has not taken yet (counted as dropped). So a
page that falls behind or stops reading gets fewer frames and costs the source nothing: the DDS side never waits
for a page and no page's backlog grows beyond one frame, its pending topology (newest wins) and a bounded list
of events. A page that acknowledges what it has drawn ({"type": "ack"}) gets at most ACK_WINDOW positions
messages per object ahead of its acknowledgements, so frames wait in the mailbox (where a newer one replaces
them) rather than in the socket buffers (where they would only add latency).

Driving: a page that sends {"type": "drive", "token": ...} with the run's token becomes the one driver; its
hand targets are checked, clamped to the workspace box, limited in rate and in speed, and sent to the emulator
(`HandLink`, loopback UDP, see hapticsim.emulator.live_hand). Watching needs nothing. A bad message gets an
error reply and a log line, never an exception out of the connection's handler.
"""
from __future__ import annotations

import asyncio
import collections
import hmac
import json
import logging
import math
import mimetypes
import socket
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from websockets.asyncio.server import Server, ServerConnection, serve
from websockets.datastructures import Headers
from websockets.exceptions import ConnectionClosed
from websockets.http11 import Request, Response

from hapticsim.vbus.server_process import repo_root

from . import wire
from .replay import Recording
from .scene import Scene, Snapshot

log = logging.getLogger("hapticsim.viewer")
ACK_WINDOW = 2  # positions messages per object a page that acknowledges may have unacknowledged

POSITION_KINDS = (wire.KIND_POSITIONS, wire.KIND_POSITIONS_RAW)
WEB_DIR = Path(__file__).resolve().parent / "web"
THREE_VERSION = "0.187.0"  # tools/setup installs exactly this one


def three_dir() -> Path:
    """Where tools/setup's npm step puts three.js (git-ignored)."""
    return repo_root() / "build" / "web-vendor" / "node_modules" / "three"


def three_missing() -> str | None:
    """None when three.js is installed, else the one-line reason and the fix."""
    main = three_dir() / "build" / "three.module.js"
    if not main.is_file():
        return f"three.js is not installed ({main} missing): run tools/setup (npm install three@{THREE_VERSION})"
    return None


@dataclass
class Workspace:
    """The box hand targets are clamped to (m), how fast the target may move (m/s), and how fast the jaws may
    close or open (closing fraction per second: 4 closes them fully in a quarter of a second)."""
    centre: tuple[float, float, float] = (0.0, 0.0, 0.0)
    half: float = 0.05
    max_speed: float = 0.25
    max_jaw_rate: float = 4.0

    def clamp(self, p: list[float]) -> list[float]:
        return [min(max(v, c - self.half), c + self.half) for v, c in zip(p, self.centre)]


class HandLink:
    """Sends checked hand targets to the emulator's live-hand socket (loopback UDP: a gone emulator costs nothing).

    Targets beyond `max_hz` per second are dropped (counted); a target further from the last one sent than
    max_speed allows for the time elapsed is pulled back onto that sphere. The jaw (closing fraction) is
    clamped to 0..1 and moves from the last one sent by at most max_jaw_rate per second."""

    def __init__(self, port: int, workspace: Workspace, max_hz: float = 120.0) -> None:
        self.addr = ("127.0.0.1", port)
        self.ws = workspace
        self.min_interval = 1.0 / max_hz
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))  # loopback only: an unbound sender would bind the wildcard address
        self.sock.setblocking(False)
        self.last: list[float] | None = None
        self.last_jaw = 0.0
        self.last_t = 0.0
        self.sent = 0
        self.dropped = 0

    def send(self, p: list[float], jaw: float, buttons: int, now: float | None = None) -> list[float] | None:
        """The target sent (clamped, speed-limited), or None when the rate limit dropped it."""
        now = time.monotonic() if now is None else now
        if self.last is not None and now - self.last_t < self.min_interval:
            self.dropped += 1
            return None
        q = self.ws.clamp(p)
        j = min(max(jaw, 0.0), 1.0)
        dt = self.min_interval if self.last is None else max(now - self.last_t, self.min_interval)
        if self.last is not None:
            d = [a - b for a, b in zip(q, self.last)]
            dist = math.sqrt(sum(v * v for v in d))
            reach = self.ws.max_speed * dt
            if dist > reach:
                q = [b + v * reach / dist for b, v in zip(self.last, d)]
        jaw_step = self.ws.max_jaw_rate * dt  # from open (0) before the first target
        j = min(max(j, self.last_jaw - jaw_step), self.last_jaw + jaw_step)
        self.last, self.last_jaw, self.last_t = q, j, now
        try:
            self.sock.sendto(json.dumps({"p": q, "jaw": j, "buttons": buttons}).encode(), self.addr)
        except OSError as exc:  # nothing listening yet, or a full buffer: the next target follows
            log.debug("hand target not sent: %s", exc)
        self.sent += 1
        return q

    def close(self) -> None:
        self.sock.close()


@dataclass
class Client:
    ws: ServerConnection
    id: int
    frame: list[str | bytes] | None = None
    topology: dict[int, bytes] = field(default_factory=dict)
    events: collections.deque[str] = field(default_factory=lambda: collections.deque(maxlen=256))
    control: collections.deque[str] = field(default_factory=lambda: collections.deque(maxlen=64))
    wake: asyncio.Event = field(default_factory=asyncio.Event)
    sent_topology: dict[int, int] = field(default_factory=dict)
    sent_positions: dict[int, int] = field(default_factory=dict)
    event_seq: int = 0
    frames_sent: int = 0
    frames_dropped: int = 0
    bad_messages: int = 0
    latency_ms: float | None = None
    page_frames: int = 0
    acks: bool = False     # the page acknowledges drawn positions: flow control on (see the module comment)
    in_flight: int = 0     # positions messages sent and not acknowledged yet
    # replay cursor (replay mode only)
    t: float = 0.0
    playing: bool = True
    speed: float = 1.0

    def post_frame(self, frame: list[str | bytes]) -> None:
        if self.frame is not None:
            self.frames_dropped += 1
        self.frame = frame
        self.wake.set()

    def post_control(self, text: str) -> None:
        self.control.append(text)
        self.wake.set()


class Bridge:
    def __init__(self, scene: Scene | None = None, recording: Recording | None = None, token: str | None = None,
                 hand: HandLink | None = None, fps: float = 60.0, quantise: bool = True) -> None:
        if (scene is None) == (recording is None):
            raise ValueError("a bridge shows either a live scene or a recording")
        self.scene = scene
        self.recording = recording
        self.token = token
        self.hand = hand
        self.fps = fps
        self.quantise = quantise
        self._encoders: dict[int, wire.PositionEncoder] = {}  # per object: its scratch fits its node count
        self.clients: dict[int, Client] = {}
        self.driver: Client | None = None
        self._next_id = 0
        self.server: Server | None = None
        self.port = 0
        self.encode_s = 0.0
        self.encoded_frames = 0
        self._rate_t0 = time.monotonic()
        self._rate_n0 = 0
        self.sample_hz = 0.0
        self.tick_failures = 0

    # ---- HTTP ---------------------------------------------------------------------------------------
    def _file(self, path: str) -> Path | None:
        if path in ("/", "/index.html"):
            return WEB_DIR / "index.html"
        for prefix, base in (("/app/", WEB_DIR), ("/vendor/three/", three_dir())):
            if path.startswith(prefix):
                p = (base / path[len(prefix):]).resolve()
                return p if p.is_relative_to(base.resolve()) and p.is_file() else None
        return None

    def _http(self, connection: ServerConnection, request: Request) -> Response | None:
        path = request.path.split("?", 1)[0]
        if path == "/ws":
            return None
        f = self._file(path)
        if f is None:
            return connection.respond(404, f"not found: {path[:100]}\n")
        ctype = mimetypes.guess_type(f.name)[0] or "application/octet-stream"
        if f.suffix == ".js":
            ctype = "text/javascript"
        body = f.read_bytes()
        headers = Headers([("Content-Type", ctype), ("Content-Length", str(len(body))), ("Cache-Control", "no-cache")])
        return Response(200, "OK", headers, body)

    # ---- lifecycle ----------------------------------------------------------------------------------
    async def start(self, host: str = "127.0.0.1", port: int = 0) -> None:
        self.server = await serve(self._connection, host, port, process_request=self._http, compression=None,
                                  max_size=wire.MAX_PAGE_MESSAGE * 4, write_limit=1 << 18)
        self.port = int(next(iter(self.server.sockets)).getsockname()[1])
        self._ticker = asyncio.create_task(self._tick_loop())

    async def stop(self) -> None:
        self._ticker.cancel()
        if self.server is not None:
            self.server.close()
            await self.server.wait_closed()
        if self.hand is not None:
            self.hand.close()

    def hello(self, c: Client) -> str:
        info: dict[str, Any] = {"client": c.id, "mode": "replay" if self.recording else "live", "fps": self.fps,
                                "drive": self.hand is not None}
        if self.hand is not None:
            info["workspace"] = {"centre": list(self.hand.ws.centre), "half": self.hand.ws.half}
        if self.recording is not None:
            info["duration"] = self.recording.duration
            info["marks"] = self.recording.marks()
        return wire.text("hello", **info)

    async def _connection(self, ws: ServerConnection) -> None:
        self._next_id += 1
        c = Client(ws, self._next_id)
        self.clients[c.id] = c
        log.info("page %d connected from %s", c.id, ws.remote_address)
        sender = asyncio.create_task(self._sender(c))
        try:
            await ws.send(self.hello(c))
            async for raw in ws:
                self._on_message(c, raw)
        except ConnectionClosed:
            pass
        finally:
            sender.cancel()
            self.clients.pop(c.id, None)
            if self.driver is c:
                self.driver = None
                log.info("page %d stopped driving (disconnected)", c.id)
            log.info("page %d gone: %d frames sent, %d dropped", c.id, c.frames_sent, c.frames_dropped)

    async def _sender(self, c: Client) -> None:
        try:
            while True:
                await c.wake.wait()
                c.wake.clear()
                while c.control:
                    await c.ws.send(c.control.popleft())
                for oid in list(c.topology):
                    await c.ws.send(c.topology.pop(oid))
                while c.events:
                    await c.ws.send(c.events.popleft())
                frame = c.frame
                if frame is None:
                    continue
                parts = sum(1 for p in frame if isinstance(p, bytes) and p[0] in POSITION_KINDS)
                if c.acks and parts and c.in_flight >= ACK_WINDOW * parts:
                    continue  # held in the mailbox until the page acknowledges (wakes the sender)
                c.frame = None
                c.in_flight += parts
                for part in frame:
                    if isinstance(part, bytes) and part[0] in POSITION_KINDS:
                        # The send time is stamped as the frame leaves, after any wait for the page.
                        part = part[:32] + np.float64(time.time() * 1e3).tobytes() + part[40:]
                    await c.ws.send(part)
                c.frames_sent += 1
        except (ConnectionClosed, asyncio.CancelledError):
            pass

    # ---- page messages ------------------------------------------------------------------------------
    def _error(self, c: Client, why: str) -> None:
        c.bad_messages += 1
        if c.bad_messages <= 20 or c.bad_messages % 100 == 0:
            log.warning("page %d: bad message (%d so far): %s", c.id, c.bad_messages, why)
        c.post_control(wire.text("error", error=why))

    def _on_message(self, c: Client, raw: str | bytes) -> None:
        try:
            msg = wire.check_page_message(raw)
            self._handle(c, msg)
        except wire.BadMessage as exc:
            self._error(c, str(exc))
        except Exception as exc:  # noqa: BLE001 - a page must never take the bridge down
            log.exception("page %d: message handler failed", c.id)
            self._error(c, f"internal error: {exc.__class__.__name__}")

    def _handle(self, c: Client, msg: dict[str, Any]) -> None:
        kind = msg["type"]
        if kind == "drive":
            if self.hand is None:
                raise wire.BadMessage("driving is off: this bridge has no emulator to drive")
            if self.token is None or not hmac.compare_digest(msg["token"].encode(), self.token.encode()):
                raise wire.BadMessage("drive refused: wrong token (the main command prints it)")
            if self.driver is not None and self.driver is not c:
                raise wire.BadMessage(f"drive refused: page {self.driver.id} drives; one page drives at a time")
            self.driver = c
            log.info("page %d drives", c.id)
            c.post_control(wire.text("drive", granted=True))
        elif kind == "release":
            if self.driver is c:
                self.driver = None
                log.info("page %d released the instrument", c.id)
            c.post_control(wire.text("drive", granted=False))
        elif kind == "hand":
            if self.hand is None or self.driver is not c:
                raise wire.BadMessage("hand target refused: this page does not drive (send drive with the token)")
            sent = self.hand.send(msg["p"], msg["jaw"], msg["buttons"])
            if sent is None and self.hand.dropped % 50 == 1:
                c.post_control(wire.text("error", error="hand targets faster than the rate limit are dropped"))
        elif kind == "replay":
            if self.recording is None:
                raise wire.BadMessage("replay control on a live view")
            op = msg["op"]
            if op == "play":
                c.playing = True
            elif op == "pause":
                c.playing = False
            elif op == "speed":
                c.speed = msg["speed"]
            else:
                c.t = min(msg["t"], self.recording.duration)
                c.event_seq = self.recording.event_seq_at(c.t)
            c.post_control(wire.text("replay", t=c.t, playing=c.playing, speed=c.speed))
        elif kind == "stats":
            c.latency_ms, c.page_frames = msg["latency_ms"], msg["frames"]
        elif kind == "ack":
            # What was sent before the first ack was sent without a window: the count starts here.
            c.in_flight = 0 if not c.acks else max(0, c.in_flight - msg["n"])
            c.acks = True
            c.wake.set()

    # ---- the display-rate tick ----------------------------------------------------------------------
    async def _tick_loop(self) -> None:
        period = 1.0 / self.fps
        nxt = time.monotonic()
        while True:
            nxt += period
            await asyncio.sleep(max(0.0, nxt - time.monotonic()))
            now = time.monotonic()
            if now - nxt > 5 * period:
                nxt = now  # a stalled loop resumes at the rate, it does not burst
            try:
                self.tick(period)
            except Exception:  # noqa: BLE001 - one bad sample must not stop the view
                self.tick_failures += 1
                if self.tick_failures <= 3 or self.tick_failures % 1000 == 0:
                    log.exception("viewer tick failed (%d so far)", self.tick_failures)

    def tick(self, period: float) -> None:
        """One display frame for every page."""
        if self.scene is not None:
            now = time.monotonic()
            if now - self._rate_t0 >= 1.0:
                self.sample_hz = (self.scene.position_samples - self._rate_n0) / (now - self._rate_t0)
                self._rate_t0, self._rate_n0 = now, self.scene.position_samples
            snap = self.scene.snapshot(min((c.event_seq for c in self.clients.values()), default=0))
            cache: dict[tuple[int, int], bytes] = {}
            for c in list(self.clients.values()):
                self._post(c, snap, cache)
        else:
            assert self.recording is not None
            for c in list(self.clients.values()):
                if c.playing:
                    c.t = min(c.t + period * c.speed, self.recording.duration)
                self._post(c, self.recording.snapshot(c.t, c.event_seq), {})

    def encode(self, oid: int, revision: int, sim_time_s: float, stamp_ms: float,
               xyz: np.ndarray) -> bytes:  # type: ignore[type-arg]
        if not self.quantise:
            return wire.encode_positions_raw(oid, revision, sim_time_s, stamp_ms, 0.0, xyz)
        enc = self._encoders.get(oid)
        if enc is None:
            enc = self._encoders[oid] = wire.PositionEncoder()
        return enc.encode(oid, revision, sim_time_s, stamp_ms, 0.0, xyz)

    def _post(self, c: Client, snap: Snapshot, cache: dict[tuple[int, int], bytes]) -> None:
        for oid, topo in snap.topology.items():
            if c.sent_topology.get(oid) != topo.seq:
                c.sent_topology[oid] = topo.seq
                c.topology[oid] = topo.message
                c.wake.set()
        for seq, ev in snap.events:
            if seq > c.event_seq:
                c.events.append(wire.text("event", **ev))
                c.event_seq = seq
                c.wake.set()
        frame: list[str | bytes] = []
        for oid, pos in snap.positions.items():
            if c.sent_positions.get(oid) == pos.seq:
                continue
            c.sent_positions[oid] = pos.seq
            key = (oid, pos.seq)
            if key not in cache:
                t0 = time.perf_counter()
                cache[key] = self.encode(oid, pos.revision, pos.sim_time_s, pos.stamp_ms, pos.xyz)
                self.encode_s += time.perf_counter() - t0
                self.encoded_frames += 1
            frame.append(cache[key])
        extra: dict[str, Any] = {"rates": {"samples_hz": round(self.sample_hz, 1), "fps": self.fps,
                                           "sent": c.frames_sent, "dropped": c.frames_dropped,
                                           "pages": len(self.clients)},
                                 "driving": self.driver is c, "driver": self.driver.id if self.driver else None}
        if self.recording is not None:
            extra["replay"] = {"t": c.t, "playing": c.playing, "speed": c.speed}
        frame.append(snap.state_message(extra))
        c.post_frame(frame)


class BridgeThread:
    """A bridge on its own event loop in a background thread (the CLI's DDS thread and tests use it)."""

    def __init__(self, bridge: Bridge, host: str = "127.0.0.1", port: int = 0) -> None:
        self.bridge = bridge
        self.loop = asyncio.new_event_loop()
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, args=(host, port), daemon=True, name="viewer-bridge")
        self._thread.start()
        self._ready.wait(10.0)
        if self._error is not None:
            raise self._error
        self.port = bridge.port

    def _run(self, host: str, port: int) -> None:
        asyncio.set_event_loop(self.loop)
        try:
            self.loop.run_until_complete(self.bridge.start(host, port))
        except BaseException as exc:  # noqa: BLE001 - handed to the starting thread
            self._error = exc
            self._ready.set()
            return
        self._ready.set()
        self.loop.run_forever()
        self.loop.run_until_complete(self.bridge.stop())
        self.loop.close()

    def call(self, fn: Any, *args: Any) -> Any:
        """Runs fn(*args) on the bridge's loop and returns its result."""
        fut: asyncio.Future[Any] = asyncio.run_coroutine_threadsafe(self._call(fn, *args), self.loop)
        return fut.result(10.0)

    @staticmethod
    async def _call(fn: Any, *args: Any) -> Any:
        return fn(*args)

    def stop(self) -> None:
        if self.loop.is_running():
            self.loop.call_soon_threadsafe(self.loop.stop)
        self._thread.join(10.0)

    def __enter__(self) -> "BridgeThread":
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()
