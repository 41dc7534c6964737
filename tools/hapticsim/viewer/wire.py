"""What the bridge sends a page, and how a page's messages are checked.

Binary messages (little-endian), one per WebSocket message, first byte the kind:

  kind 1, positions (the mesh of one object at display rate), 64-byte header then the nodes:
      u8 kind, u8[3] 0, u32 object_id, u32 revision, u32 node_count,
      f64 sim_time_s, f64 stamp_ms (wall clock, ms since the epoch, when the bridge took the DDS sample),
      f64 sent_ms (wall clock when the bridge sent it), f32[3] lo, f32[3] step,
      u16[3][node_count] q, planar (every x, then every y, then every z):
      coordinate c of node i = lo[c] + step[c] * q[c * node_count + i]
    Quantised on the frame's own bounding box: 65535 steps across it (a 10 cm mesh: 1.5 um), half the
    float32 size, decoded in the page with one multiply-add per coordinate. Planar because the bridge then
    quantises each coordinate as one contiguous run (a few vectorised passes, no per-node Python work).

  kind 2, topology (on change only), 32-byte header then the arrays:
      u8 kind, u8[3] 0, u32 object_id, u32 revision, u32 node_count, u32 face_count, u32 cut_edge_count,
      u32 name_bytes, u32 0, u32[face_count*3] triangles, u32[cut_edge_count*2] cut edges (node pairs:
      open edges that were not open in the first topology the bridge saw), f32[node_count*3] homes
      (empty when the publisher has none), then the UTF-8 name padded to 4 bytes.

Text messages are JSON objects with a "type": hello, state (tools, forces, device status, rates at display
rate), event (contact and cut events as they arrive), drive (the answer to a drive request), replay (the
replay cursor), error (the answer to a bad message). A page sends JSON objects too (drive, release, hand,
replay, stats, and ack: {"type": "ack", "n": k} once it has drawn k positions messages); `check_page_message`
returns the checked message or raises `BadMessage` with the one-line reason the page is told.
"""
from __future__ import annotations

import json
import math
import struct
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

KIND_POSITIONS = 1
KIND_TOPOLOGY = 2
KIND_POSITIONS_RAW = 3  # as kind 1 with lo = step = 0 and float32 coordinates: the benchmark's baseline
POSITIONS_HEADER = struct.Struct("<B3xIIIddd3f3f")
TOPOLOGY_HEADER = struct.Struct("<B3xIIIIIII")
assert POSITIONS_HEADER.size == 64 and TOPOLOGY_HEADER.size == 32

MAX_PAGE_MESSAGE = 4096  # bytes: a page sends only small control messages


class PositionEncoder:
    """Kind-1 messages; keeps its scratch arrays between frames (no per-frame allocation beyond the message)."""

    def __init__(self) -> None:
        self._f = np.zeros((3, 0), dtype=np.float32)
        self._q = np.zeros((3, 0), dtype=np.uint16)

    def encode(self, object_id: int, revision: int, sim_time_s: float, stamp_ms: float, sent_ms: float,
               xyz: npt.NDArray[np.float32]) -> bytes:
        """xyz: (n, 3) or (3 n,) float32 positions -> a kind-1 message."""
        pts = np.asarray(xyz, dtype=np.float32).reshape(-1, 3)
        n = pts.shape[0]
        if self._f.shape[1] != n:
            self._f = np.empty((3, n), dtype=np.float32)
            self._q = np.empty((3, n), dtype=np.uint16)
        f, q = self._f, self._q
        if n == 0:
            lo = step = np.zeros(3, dtype=np.float32)
        else:
            np.copyto(f, pts.T)  # one transposing copy: every later pass runs over contiguous rows
            lo = f.min(axis=1)
            span = f.max(axis=1) - lo
            live = span > 0
            step = np.where(live, span / np.float32(65535), np.float32(1)).astype(np.float32)
            inv = np.where(live, np.float32(1) / step, np.float32(0)).astype(np.float32)
            np.subtract(f, lo[:, None], out=f)
            np.multiply(f, inv[:, None], out=f)
            # Round half up (the cast truncates). No clip: x - min >= 0 exactly, and span * (1 / step) stays
            # within float32 rounding of 65535, so every value lies in [0.5, 65536).
            np.add(f, np.float32(0.5), out=f)
            np.copyto(q, f, casting="unsafe")
        head = POSITIONS_HEADER.pack(KIND_POSITIONS, object_id, revision, n, sim_time_s, stamp_ms, sent_ms,
                                     *lo.tolist(), *step.tolist())
        return head + q.tobytes()


def encode_positions(object_id: int, revision: int, sim_time_s: float, stamp_ms: float, sent_ms: float,
                     xyz: npt.NDArray[np.float32]) -> bytes:
    """xyz: (n, 3) float32 positions -> a kind-1 message (a PositionEncoder for one frame)."""
    return PositionEncoder().encode(object_id, revision, sim_time_s, stamp_ms, sent_ms, xyz)


def encode_positions_raw(object_id: int, revision: int, sim_time_s: float, stamp_ms: float, sent_ms: float,
                         xyz: npt.NDArray[np.float32]) -> bytes:
    pts = np.ascontiguousarray(xyz, dtype=np.float32).reshape(-1)
    head = POSITIONS_HEADER.pack(KIND_POSITIONS_RAW, object_id, revision, pts.size // 3, sim_time_s, stamp_ms,
                                 sent_ms, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    return head + pts.tobytes()


@dataclass
class Positions:
    object_id: int
    revision: int
    sim_time_s: float
    stamp_ms: float
    sent_ms: float
    xyz: npt.NDArray[np.float32]


def decode_positions(data: bytes) -> Positions:
    kind, oid, rev, n, t, stamp, sent, *rest = POSITIONS_HEADER.unpack_from(data)
    if kind != KIND_POSITIONS:
        raise ValueError(f"not a positions message (kind {kind})")
    lo = np.array(rest[:3], dtype=np.float32)
    step = np.array(rest[3:], dtype=np.float32)
    q = np.frombuffer(data, dtype=np.uint16, count=3 * n, offset=POSITIONS_HEADER.size).reshape(3, n).T
    return Positions(oid, rev, t, stamp, sent, lo + step * q.astype(np.float32))


def open_edges(triangles: npt.NDArray[np.uint32]) -> npt.NDArray[np.int64]:
    """(k, 2) sorted node pairs of the edges that belong to exactly one triangle."""
    tri = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    if tri.size == 0:
        return np.zeros((0, 2), dtype=np.int64)
    e = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
    e.sort(axis=1)
    uniq, counts = np.unique(e, axis=0, return_counts=True)
    return uniq[counts == 1]


def new_open_edges(now: npt.NDArray[np.int64], first: npt.NDArray[np.int64]) -> npt.NDArray[np.int64]:
    """The open edges of `now` that are not open in `first` (both from open_edges): the cut's lips."""
    if now.size == 0 or first.size == 0:
        return now
    big = int(max(now.max(), first.max())) + 1
    a = now[:, 0] * big + now[:, 1]
    b = first[:, 0] * big + first[:, 1]
    return now[~np.isin(a, b)]


def encode_topology(object_id: int, name: str, revision: int, node_count: int,
                    triangles: npt.NDArray[np.uint32], cut_edges: npt.NDArray[np.int64],
                    home_xyz: npt.NDArray[np.float32]) -> bytes:
    tri = np.asarray(triangles, dtype=np.uint32).reshape(-1)
    cuts = np.asarray(cut_edges, dtype=np.uint32).reshape(-1)
    home = np.asarray(home_xyz, dtype=np.float32).reshape(-1)
    raw_name = name.encode("utf-8")
    pad = (-len(raw_name)) % 4
    head = TOPOLOGY_HEADER.pack(KIND_TOPOLOGY, object_id, revision, node_count, tri.size // 3, cuts.size // 2,
                                len(raw_name), 0)
    return head + tri.tobytes() + cuts.tobytes() + home.tobytes() + raw_name + b"\0" * pad


def text(message_type: str, /, **fields: Any) -> str:
    return json.dumps({"type": message_type, **fields}, separators=(",", ":"), allow_nan=False)


class BadMessage(ValueError):
    """A page's message that is not one the bridge accepts; str() is the reason the page is told."""


PAGE_TYPES = ("drive", "release", "hand", "replay", "stats", "ack")
REPLAY_OPS = ("play", "pause", "seek", "speed")


def _number(msg: dict[str, Any], name: str, lo: float, hi: float, default: float | None = None) -> float:
    v = msg.get(name, default)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise BadMessage(f"field {name!r}: {v!r}: expected a finite number in {lo:g}..{hi:g}")
    if not lo <= v <= hi:
        raise BadMessage(f"field {name!r}: {v!r}: expected a number in {lo:g}..{hi:g}")
    return float(v)


def check_page_message(raw: str | bytes) -> dict[str, Any]:
    """The checked message (numbers finite and in range, fields present) or BadMessage."""
    if isinstance(raw, bytes):
        raise BadMessage("binary message: a page sends JSON text only")
    if len(raw) > MAX_PAGE_MESSAGE:
        raise BadMessage(f"message of {len(raw)} bytes: at most {MAX_PAGE_MESSAGE}")
    try:
        msg = json.loads(raw)
    except (json.JSONDecodeError, RecursionError) as exc:
        raise BadMessage(f"not JSON ({exc.__class__.__name__}: {str(exc)[:60]})") from None
    if not isinstance(msg, dict):
        raise BadMessage(f"expected a JSON object, got {type(msg).__name__}")
    kind = msg.get("type")
    if kind not in PAGE_TYPES:
        raise BadMessage(f"field 'type': {str(kind)[:40]!r}: expected one of {', '.join(PAGE_TYPES)}")
    out: dict[str, Any] = {"type": kind}
    if kind == "drive":
        token = msg.get("token")
        if not isinstance(token, str) or len(token) > 200:
            raise BadMessage("field 'token': expected a string")
        out["token"] = token
    elif kind == "hand":
        p = msg.get("p")
        if not isinstance(p, list) or len(p) != 3:
            raise BadMessage(f"field 'p': {str(p)[:40]}: expected [x, y, z] in metres")
        out["p"] = [_number({"p": v}, "p", -10.0, 10.0) for v in p]
        # The jaws' closing fraction: any finite number in a sane range is taken, HandLink clamps it to 0..1.
        out["jaw"] = _number(msg, "jaw", -10.0, 10.0, 0.0)
        out["buttons"] = int(_number(msg, "buttons", 0, 15, 0))
    elif kind == "replay":
        op = msg.get("op")
        if op not in REPLAY_OPS:
            raise BadMessage(f"field 'op': {str(op)[:40]!r}: expected one of {', '.join(REPLAY_OPS)}")
        out["op"] = op
        if op == "seek":
            out["t"] = _number(msg, "t", 0.0, 1e7)
        elif op == "speed":
            out["speed"] = _number(msg, "speed", 0.01, 100.0)
    elif kind == "ack":
        out["n"] = int(_number(msg, "n", 1, 1e9, 1))
    elif kind == "stats":
        out["latency_ms"] = _number(msg, "latency_ms", 0.0, 1e6)
        out["frames"] = int(_number(msg, "frames", 0, 1e12))
    return out
