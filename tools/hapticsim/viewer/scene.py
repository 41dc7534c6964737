"""What the viewer knows of a run: the newest sample of every stream and the events, fed from DDS or a recording.

`Scene.apply(topic, sample, stamp_ms)` takes a DDS sample (the IdlStruct of hapticsim.dds.topics) or the same
sample as the plain dict a recording holds. Streams keep only their newest sample (the pages want the present,
not a backlog); events are kept in order with a sequence number so each page can take the ones it has not seen.
Thread-safe: the DDS thread writes, the bridge's loop reads snapshots.
"""
from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from hapticsim.dds.record_format import to_plain
from hapticsim.dds.topics import (TOPIC_BOARD_PATCH, TOPIC_CONTACT_EVENT, TOPIC_CUT_EVENT, TOPIC_DEVICE_STATUS, TOPIC_FORCE,
                                  TOPIC_MESH_POSITIONS, TOPIC_MESH_TOPOLOGY, TOPIC_TOOL_STATE)

from . import wire

MAX_EVENTS = 4096


def _get(s: Any, name: str) -> Any:
    return s[name] if isinstance(s, dict) else getattr(s, name)


def _vec(v: Any) -> list[float]:
    return [float(_get(v, "x")), float(_get(v, "y")), float(_get(v, "z"))]


def _enum_name(v: Any) -> str:
    return v if isinstance(v, str) else str(getattr(v, "name", v))


@dataclass
class Topology:
    object_id: int
    name: str
    revision: int
    node_count: int
    message: bytes           # wire.encode_topology
    seq: int


@dataclass
class MeshFrame:
    object_id: int
    revision: int
    sim_time_s: float
    stamp_ms: float
    xyz: npt.NDArray[np.float32]
    seq: int


@dataclass
class Snapshot:
    """A consistent view at one moment: what a page is sent (seq values tell a page's sender what is new)."""
    topology: dict[int, Topology]
    positions: dict[int, MeshFrame]
    tools: dict[int, dict[str, Any]]
    forces: dict[int, dict[str, Any]]
    device: dict[str, Any] | None
    sim_time_s: float
    events: list[tuple[int, dict[str, Any]]]
    patches: dict[int, dict[str, Any]] = field(default_factory=dict)

    def state_message(self, extra: dict[str, Any]) -> str:
        """The display-rate JSON message: tools, forces, device status and the caller's rates."""
        return wire.text("state", sim_time_s=self.sim_time_s, tools=list(self.tools.values()),
                         forces=list(self.forces.values()), patches=list(self.patches.values()), device=self.device,
                         **extra)


@dataclass
class Scene:
    topology: dict[int, Topology] = field(default_factory=dict)
    positions: dict[int, MeshFrame] = field(default_factory=dict)
    tools: dict[int, dict[str, Any]] = field(default_factory=dict)
    forces: dict[int, dict[str, Any]] = field(default_factory=dict)
    device: dict[str, Any] | None = None
    patches: dict[int, dict[str, Any]] = field(default_factory=dict)
    events: list[tuple[int, dict[str, Any]]] = field(default_factory=list)
    first_open: dict[int, npt.NDArray[np.int64]] = field(default_factory=dict)
    seq: int = 0
    position_samples: int = 0
    sim_time_s: float = 0.0
    lock: threading.Lock = field(default_factory=threading.Lock)

    def _next(self) -> int:
        self.seq += 1
        return self.seq

    def apply(self, topic: str, s: Any, stamp_ms: float) -> None:
        with self.lock:
            self._apply(topic, s, stamp_ms)

    def _apply(self, topic: str, s: Any, stamp_ms: float) -> None:
        if topic == TOPIC_MESH_POSITIONS:
            oid = int(_get(s, "object_id"))
            xyz = np.asarray(_get(s, "xyz"), dtype=np.float32)
            t = int(_get(s, "sim_time_ns")) * 1e-9
            self.positions[oid] = MeshFrame(oid, int(_get(s, "revision")), t, stamp_ms, xyz, self._next())
            self.position_samples += 1
            self.sim_time_s = max(self.sim_time_s, t)
        elif topic == TOPIC_MESH_TOPOLOGY:
            oid = int(_get(s, "object_id"))
            tri = np.asarray(_get(s, "triangles"), dtype=np.uint32)
            opened = wire.open_edges(tri)
            first = self.first_open.setdefault(oid, opened)
            cuts = wire.new_open_edges(opened, first)
            name, rev, n = str(_get(s, "name")), int(_get(s, "revision")), int(_get(s, "node_count"))
            home = np.asarray(_get(s, "home_xyz"), dtype=np.float32)
            msg = wire.encode_topology(oid, name, rev, n, tri, cuts, home)
            self.topology[oid] = Topology(oid, name, rev, n, msg, self._next())
        elif topic == TOPIC_TOOL_STATE:
            tid = int(_get(s, "tool_id"))
            self.tools[tid] = {"id": tid, "point": _vec(_get(s, "point")), "axis": _vec(_get(s, "axis")),
                               "jaw": float(_get(s, "jaw")), "in_contact": bool(_get(s, "in_contact")),
                               "face": int(_get(s, "contact_face"))}
        elif topic == TOPIC_FORCE:
            tid = int(_get(s, "tool_id"))
            self.forces[tid] = {"id": tid, "force": _vec(_get(s, "force")), "normal": float(_get(s, "normal")),
                                "bar": float(_get(s, "bar"))}
        elif topic == TOPIC_DEVICE_STATUS:
            self.device = {"identity": str(_get(s, "identity")), "state": int(_get(s, "state")),
                           "faults": int(_get(s, "faults")), "loop_hz": float(_get(s, "loop_hz")),
                           "stream_hz": float(_get(s, "stream_hz")), "bus_load": float(_get(s, "bus_load")),
                           "link_up": bool(_get(s, "link_up"))}
        elif topic == TOPIC_BOARD_PATCH:
            # The patch the host downloaded to the board, as mesh ids of topology `revision`: drawn as it is,
            # never rebuilt from the topology.
            tid = int(_get(s, "tool_id"))
            ids = lambda name: [int(v) for v in _get(s, name)]  # noqa: E731
            self.patches[tid] = {"tool": tid, "patch_id": int(_get(s, "patch_id")),
                                 "object": int(_get(s, "object_id")), "revision": int(_get(s, "revision")),
                                 "face": int(_get(s, "contact_face")), "faces": ids("faces"),
                                 "nodes": ids("nodes"), "ring": ids("ring_nodes"), "seq": self._next()}
        elif topic in (TOPIC_CONTACT_EVENT, TOPIC_CUT_EVENT):
            plain = s if isinstance(s, dict) else to_plain(s)
            ev = {"topic": "contact" if topic == TOPIC_CONTACT_EVENT else "cut", "kind": _enum_name(plain["kind"]),
                  "tool": int(plain["tool_id"]), "t": int(plain["sim_time_ns"]) * 1e-9,
                  "face": int(plain["face"]), "point": _vec(plain["point"])}
            self.events.append((self._next(), ev))
            del self.events[:-MAX_EVENTS]

    def snapshot(self, events_after: int = 0) -> Snapshot:
        """The newest of every stream and the events with a sequence number above `events_after`."""
        with self.lock:
            evs = [e for e in self.events[-MAX_EVENTS:] if e[0] > events_after] if (
                self.events and self.events[-1][0] > events_after) else []
            return Snapshot(dict(self.topology), dict(self.positions), dict(self.tools), dict(self.forces),
                            self.device, self.sim_time_s, evs, dict(self.patches))
