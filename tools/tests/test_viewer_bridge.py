"""The viewer's bridge without a browser: the wire format, pages that disconnect or fall behind, malformed
messages, and driving (token, one driver, clamping, the emulator's live hand)."""
from __future__ import annotations

import asyncio
import json
import socket
import time
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from websockets.asyncio.client import ClientConnection, connect

from hapticsim import protocol as P
from hapticsim.dds.topics import TOPIC_FORCE, TOPIC_MESH_POSITIONS, TOPIC_MESH_TOPOLOGY
from hapticsim.emulator.device import Device, DeviceConfig
from hapticsim.emulator.hand import Trajectory
from hapticsim.emulator.live_hand import JAW_MAX_RAD, LiveTrajectory
from hapticsim.viewer import wire
from hapticsim.viewer.bridge import ACK_WINDOW, Bridge, BridgeThread, HandLink, Workspace
from hapticsim.viewer.scene import Scene
from hapticsim.viewer.synthetic import PressRun

TOKEN = "s3cret-token"


def test_positions_round_trip_within_half_a_step() -> None:
    rng = np.random.default_rng(1)
    xyz = (rng.standard_normal((1000, 3)) * 0.02).astype(np.float32)
    msg = wire.encode_positions(3, 7, 1.5, 123.0, 456.0, xyz)
    assert len(msg) == 64 + 1000 * 6
    back = wire.decode_positions(msg)
    assert (back.object_id, back.revision, back.sim_time_s, back.stamp_ms) == (3, 7, 1.5, 123.0)
    step = (xyz.max(axis=0) - xyz.min(axis=0)) / 65535
    assert np.all(np.abs(back.xyz - xyz) <= step * 0.5 + 1e-7)


def test_cut_edges_are_the_open_edges_the_first_topology_did_not_have() -> None:
    first = wire.open_edges(np.array([0, 1, 2, 0, 2, 3], dtype=np.uint32))
    # the diagonal 0-2 split into two copies: 0-2 and 0-4 become open
    now = wire.open_edges(np.array([0, 1, 2, 0, 4, 3], dtype=np.uint32))
    assert sorted(map(tuple, wire.new_open_edges(now, first).tolist())) == [(0, 2), (0, 4), (3, 4)]


@pytest.mark.parametrize("raw, why", [
    ("not json", "not JSON"), ("[1, 2]", "expected a JSON object"), ('{"type": "nope"}', "field 'type'"),
    ('{"type": "hand", "p": [0, 0]}', "field 'p'"), ('{"type": "hand", "p": [0, 0, NaN]}', "finite"),
    ('{"type": "hand", "p": [0, 0, 1e9]}', "field 'p'"), ('{"type": "hand", "p": [0, 0, 0], "jaw": 20}', "'jaw'"),
    ('{"type": "hand", "p": [0, 0, 0], "jaw": "closed"}', "'jaw'"),
    ('{"type": "replay", "op": "seek", "t": "x"}', "field 't'"), ('{"type": "drive", "token": 5}', "'token'"),
    (b"\x00\x01", "binary"), ("x" * 5000, "at most"),
])
def test_page_messages_are_checked(raw: str | bytes, why: str) -> None:
    with pytest.raises(wire.BadMessage, match=why):
        wire.check_page_message(raw)


class Udp:
    """A loopback UDP receiver standing in for the emulator's live-hand socket."""

    def __init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.port = int(self.sock.getsockname()[1])

    def received(self) -> list[dict[str, Any]]:
        out = []
        while True:
            try:
                out.append(json.loads(self.sock.recv(4096)))
            except (TimeoutError, socket.timeout):
                return out


@pytest.fixture
def live() -> Iterator[tuple[Scene, BridgeThread, Udp]]:
    scene = Scene()
    run = PressRun(side_nodes=11)
    scene.apply(TOPIC_MESH_TOPOLOGY, run.topology(), 0.0)
    udp = Udp()
    hand = HandLink(udp.port, Workspace((0.0, 0.0, 0.01), 0.02, max_speed=1e3, max_jaw_rate=1e5), max_hz=1e4)
    bt = BridgeThread(Bridge(scene=scene, token=TOKEN, hand=hand, fps=60.0))
    yield scene, bt, udp
    bt.stop()
    udp.sock.close()


def feed(scene: Scene, run: PressRun, t: float) -> None:
    for topic, s in run.samples(t):
        scene.apply(topic, s, time.time() * 1e3)


async def recv_until(ws: ClientConnection, pred: Any, timeout: float = 10.0) -> Any:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        m = await asyncio.wait_for(ws.recv(), timeout=end - time.monotonic())
        if isinstance(m, str):
            m = json.loads(m)
        if pred(m):
            return m
    raise AssertionError("no such message")


def url(bt: BridgeThread) -> str:
    return f"ws://127.0.0.1:{bt.port}/ws"


def test_a_page_gets_the_topology_positions_and_state(live: tuple[Scene, BridgeThread, Udp]) -> None:
    scene, bt, _ = live

    async def run() -> None:
        async with connect(url(bt), close_timeout=0.2) as ws:
            hello = await recv_until(ws, lambda m: isinstance(m, dict) and m["type"] == "hello")
            assert hello["mode"] == "live" and hello["drive"]
            topo = await recv_until(ws, lambda m: isinstance(m, bytes) and m[0] == wire.KIND_TOPOLOGY)
            assert wire.TOPOLOGY_HEADER.unpack_from(topo)[3] == 121
            feed(scene, PressRun(side_nodes=11), 0.7)
            pos = await recv_until(ws, lambda m: isinstance(m, bytes) and m[0] == wire.KIND_POSITIONS)
            assert wire.decode_positions(pos).xyz[:, 2].min() < -0.004
            st = await recv_until(ws, lambda m: isinstance(m, dict) and m["type"] == "state" and m["forces"])
            assert st["forces"][0]["bar"] > 1.0
    asyncio.run(run())


def test_a_page_that_disconnects_leaves_the_others_served(live: tuple[Scene, BridgeThread, Udp]) -> None:
    scene, bt, _ = live
    run = PressRun(side_nodes=11)

    async def go() -> None:
        a = await connect(url(bt), close_timeout=0.2)
        async with connect(url(bt), close_timeout=0.2) as b:
            await recv_until(a, lambda m: isinstance(m, dict) and m["type"] == "hello")
            assert bt.call(lambda: len(bt.bridge.clients)) == 2
            a.transport.abort()  # gone without a close handshake
            for k in range(30):
                feed(scene, run, 0.2 + k * 0.03)
                await asyncio.sleep(0.02)
            await recv_until(b, lambda m: isinstance(m, bytes) and m[0] == wire.KIND_POSITIONS)
            for _ in range(100):
                if bt.call(lambda: len(bt.bridge.clients)) == 1:
                    break
                await asyncio.sleep(0.05)
            assert bt.call(lambda: len(bt.bridge.clients)) == 1
    asyncio.run(go())


def test_a_page_that_acknowledges_has_at_most_the_window_of_frames_in_flight(
        live: tuple[Scene, BridgeThread, Udp]) -> None:
    """Once a page acknowledges drawn frames, the bridge sends it no more than ACK_WINDOW positions ahead of
    its acknowledgements (the rest wait in the one-frame mailbox, replaced by newer ones), and each ack lets
    the next one go."""
    scene, bt, _ = live
    run = PressRun(side_nodes=11)

    async def positions_within(ws: ClientConnection, seconds: float) -> int:
        n, end = 0, time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0:
            feed(scene, run, 0.2 + 0.5 * left)  # a new sample every turn: the mailbox always has a frame
            try:
                m = await asyncio.wait_for(ws.recv(), timeout=min(left, 0.02))
            except asyncio.TimeoutError:
                continue
            n += isinstance(m, bytes) and m[0] == wire.KIND_POSITIONS
        return n

    async def go() -> None:
        async with connect(url(bt), close_timeout=0.2) as ws:
            await recv_until(ws, lambda m: isinstance(m, dict) and m["type"] == "hello")
            assert await positions_within(ws, 0.5) > ACK_WINDOW  # no acks yet: no window
            await ws.send(json.dumps({"type": "ack", "n": 1}))  # the first ack, whatever it counts, opens the window
            assert await positions_within(ws, 1.0) == ACK_WINDOW  # then the window, however long we wait
            await ws.send(json.dumps({"type": "ack", "n": 1}))
            assert await positions_within(ws, 0.5) == 1
            client = [c for c in bt.bridge.clients.values()][0]
            assert client.frames_dropped > 10 and client.in_flight == ACK_WINDOW
    asyncio.run(go())


def test_a_slow_page_gets_frames_dropped_and_costs_the_source_nothing() -> None:
    scene = Scene()
    big = PressRun(side_nodes=200)  # 40k nodes: 240 kB frames
    scene.apply(TOPIC_MESH_TOPOLOGY, big.topology(), 0.0)
    frames = [big.positions(0.2 + 0.01 * k) for k in range(50)]
    with BridgeThread(Bridge(scene=scene, fps=60.0)) as bt:
        async def go() -> tuple[int, int]:
            slow = await connect(url(bt), max_size=None, close_timeout=0.2)
            fast_count = 0
            async with connect(url(bt), max_size=None, close_timeout=0.2) as fast:
                end = time.monotonic() + 2.5
                k = 0
                while time.monotonic() < end:
                    # the source never waits for a page: apply returns at once whatever the pages do
                    scene.apply(TOPIC_MESH_POSITIONS, {"object_id": 0, "revision": 0, "sim_time_ns": k,
                                                       "xyz": frames[k % 50].ravel()}, time.time() * 1e3)
                    k += 1
                    try:
                        m = await asyncio.wait_for(fast.recv(), timeout=0.01)
                        fast_count += isinstance(m, bytes) and m[0] == wire.KIND_POSITIONS
                    except asyncio.TimeoutError:
                        pass
            slow_client = [c for c in bt.bridge.clients.values()][0]
            dropped = slow_client.frames_dropped
            pending = 0 if slow_client.frame is None else 1
            slow.transport.abort()
            assert pending <= 1  # the mailbox holds one frame, never a backlog
            return fast_count, dropped
        fast_count, dropped = asyncio.run(go())
    assert dropped > 10, dropped
    assert fast_count > 20, fast_count


def test_malformed_messages_get_an_error_reply_and_the_page_stays(live: tuple[Scene, BridgeThread, Udp],
                                                                  caplog: pytest.LogCaptureFixture) -> None:
    scene, bt, udp = live

    async def go() -> None:
        async with connect(url(bt), close_timeout=0.2) as ws:
            for bad in ("{", "[]", '{"type": "hand", "p": [1, 2, "x"]}', b"\xff\xfe", '{"type": 3}',
                        '{"type": "replay", "op": "seek", "t": 1}'):
                await ws.send(bad)
                err = await recv_until(ws, lambda m: isinstance(m, dict) and m["type"] == "error")
                assert err["error"]
            feed(scene, PressRun(side_nodes=11), 0.5)
            await recv_until(ws, lambda m: isinstance(m, bytes) and m[0] == wire.KIND_POSITIONS)
    asyncio.run(go())
    assert udp.received() == []
    assert any("bad message" in r.getMessage() for r in caplog.records)


def test_driving_needs_the_token_and_one_page_drives(live: tuple[Scene, BridgeThread, Udp]) -> None:
    _, bt, udp = live
    hand = {"type": "hand", "p": [0.5, 0.0, 0.005], "jaw": 1.0}

    async def go() -> None:
        async with connect(url(bt), close_timeout=0.2) as a, connect(url(bt), close_timeout=0.2) as b:
            await a.send(json.dumps(hand))
            err = await recv_until(a, lambda m: isinstance(m, dict) and m["type"] == "error")
            assert "does not drive" in err["error"]
            await a.send(json.dumps({"type": "drive", "token": "guess"}))
            err = await recv_until(a, lambda m: isinstance(m, dict) and m["type"] == "error")
            assert "wrong token" in err["error"]
            await a.send(json.dumps(hand))
            await recv_until(a, lambda m: isinstance(m, dict) and m["type"] == "error")
            assert udp.received() == []
            await a.send(json.dumps({"type": "drive", "token": TOKEN}))
            assert (await recv_until(a, lambda m: isinstance(m, dict) and m["type"] == "drive"))["granted"]
            await b.send(json.dumps({"type": "drive", "token": TOKEN}))
            err = await recv_until(b, lambda m: isinstance(m, dict) and m["type"] == "error")
            assert "one page drives at a time" in err["error"]
            await a.send(json.dumps(hand))
            await asyncio.sleep(0.2)
            got = udp.received()
            assert len(got) == 1
            assert got[0]["p"] == pytest.approx([0.02, 0.0, 0.005])  # x clamped to the workspace box
            assert got[0]["jaw"] == 1.0
            await a.close()
            for _ in range(50):
                await b.send(json.dumps({"type": "drive", "token": TOKEN}))
                m = await recv_until(b, lambda m: isinstance(m, dict) and m["type"] in ("drive", "error"))
                if m["type"] == "drive":
                    break
                await asyncio.sleep(0.05)
            assert m["type"] == "drive" and m["granted"]
    asyncio.run(go())


def test_hand_targets_are_speed_limited() -> None:
    udp = Udp()
    link = HandLink(udp.port, Workspace((0.0, 0.0, 0.0), 0.05, max_speed=0.1), max_hz=100.0)
    assert link.send([0.0, 0.0, 0.0], 0.0, 0, now=10.0) == [0.0, 0.0, 0.0]
    assert link.send([0.04, 0.0, 0.0], 0.0, 0, now=10.001) is None  # faster than 100 Hz: dropped
    q = link.send([0.04, 0.0, 0.0], 0.0, 0, now=10.1)
    assert q is not None and q[0] == pytest.approx(0.01)  # 0.1 m/s for 0.1 s
    link.close()
    udp.sock.close()


def test_the_emulators_live_hand_clamps_and_limits_speed() -> None:
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    script = Trajectory.start_at([0.0, 0.0, 0.01]).move([0.0, 0.0, -0.01], 1.0)
    live = LiveTrajectory(script, rx, np.array([0.0, 0.0, 0.01]), 0.05, max_speed=0.1, wait=True)
    assert live.position(0.5) == pytest.approx([0.0, 0.0, 0.01])  # waits at the start
    assert live.jaw == 0.0  # no jaw angle before a target (as a tool without jaws)
    tx.sendto(b'{"p": [1.0, 0.0, 0.01], "jaw": 7}', rx.getsockname())
    tx.sendto(b'{"p": [NaN, 0, 0]}', rx.getsockname())
    tx.sendto(b"garbage", rx.getsockname())
    time.sleep(0.05)
    live.position(0.501)
    assert live.live and live.rejected == 2
    assert live.jaw == pytest.approx(JAW_MAX_RAD - 0.001 * live.max_jaw_speed)  # from open, at the jaw speed
    assert not live.buttons & 1  # not yet half closed
    p = live.position(0.601)
    assert p[0] == pytest.approx(0.01, abs=1e-4)  # 0.1 m/s for 0.1 s toward the clamped goal
    assert live.jaw == pytest.approx(JAW_MAX_RAD - 0.101 * live.max_jaw_speed)
    assert live.position(5.0)[0] == pytest.approx(0.05)  # the goal clamped to the box
    assert live.jaw == 0.0 and live.buttons & 1  # the closing fraction 7 clamped to 1: fully closed
    rx.close()
    tx.close()


def test_the_jaw_is_clamped_and_rate_limited() -> None:
    udp = Udp()
    link = HandLink(udp.port, Workspace((0.0, 0.0, 0.0), 0.05, max_jaw_rate=4.0), max_hz=100.0)
    p = [0.0, 0.0, 0.0]
    link.send(p, 5.0, 0, now=10.0)   # clamped to 1, and from open by at most 4/s over the 10 ms interval
    assert link.last_jaw == pytest.approx(0.04)
    link.send(p, 1.0, 0, now=10.1)
    assert link.last_jaw == pytest.approx(0.44)
    link.send(p, 0.5, 0, now=10.2)   # within reach: taken as it is
    assert link.last_jaw == pytest.approx(0.5)
    link.send(p, -3.0, 0, now=12.0)  # clamped to 0
    assert link.last_jaw == 0.0
    time.sleep(0.05)
    assert [m["jaw"] for m in udp.received()] == pytest.approx([0.04, 0.44, 0.5, 0.0])
    link.close()
    udp.sock.close()


def test_the_live_jaw_reaches_the_boards_tool_state() -> None:
    """The closing fraction a page sends becomes the jaw angle of the emulated board's tool state ([0014]'s
    grasper), the field the host publishes on DDS and the page draws the jaws with."""
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    live = LiveTrajectory(Trajectory.start_at([0.0, 0.0, 0.01]), rx, np.array([0.0, 0.0, 0.01]), 0.05)
    device = Device(DeviceConfig())
    angles = []
    for k, closing in enumerate((0.0, 0.5, 1.0)):
        tx.sendto(json.dumps({"p": [0.0, 0.0, 0.01], "jaw": closing}).encode(), rx.getsockname())
        time.sleep(0.02)
        for i in range(1000):
            t = k + i * 1e-3
            device.tick(live.position(t), live.buttons, live.jaw)
        states = [m for m in device.take_outbox() if isinstance(m, P.ToolState)]
        assert states, "the device streams its tool state"
        angles.append(states[-1].jaw)
    assert angles == pytest.approx([JAW_MAX_RAD, JAW_MAX_RAD / 2, 0.0], abs=2e-4)  # the field's LSB is 1e-4 rad
    rx.close()
    tx.close()


def test_hand_messages_from_a_page_never_reach_the_socket_unchecked(live: tuple[Scene, BridgeThread, Udp]) -> None:
    _, bt, udp = live

    async def go() -> None:
        async with connect(url(bt), close_timeout=0.2) as ws:
            await ws.send(json.dumps({"type": "drive", "token": TOKEN}))
            await recv_until(ws, lambda m: isinstance(m, dict) and m["type"] == "drive")
            for p in ([float("inf"), 0, 0], [0, 0, "1"], [True, 0, 0]):
                await ws.send(json.dumps({"type": "hand", "p": p}).replace("Infinity", "1e999"))
                await recv_until(ws, lambda m: isinstance(m, dict) and m["type"] == "error")
    asyncio.run(go())
    assert udp.received() == []
