"""A synthetic run for the viewer's tests and benchmark: a square grid pressed by one tool and let go.

The press is a Gaussian dent under the tool whose depth follows a smooth rise and fall; the force bar follows the
depth. `samples(t)` gives the samples of every stream at time t as the DDS types' plain fields, so the same run
can go to a recording (`write_recording`) or onto DDS (`DdsPublisher`).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from hapticsim.dds.record_format import write_record
from hapticsim.dds.topics import (TOPIC_BOARD_PATCH, TOPIC_CONTACT_EVENT, TOPIC_CUT_EVENT, TOPIC_DEVICE_STATUS, TOPIC_FORCE,
                                  TOPIC_MESH_POSITIONS, TOPIC_MESH_TOPOLOGY, TOPIC_TOOL_STATE)


class PressRun:
    def __init__(self, side_nodes: int = 21, size_m: float = 0.08, depth_m: float = 0.006, press_s: float = 1.0,
                 start_s: float = 0.2, stiffness: float = 400.0, second_tool: bool = False) -> None:
        n = side_nodes
        xs = np.linspace(-size_m / 2, size_m / 2, n)
        gx, gy = np.meshgrid(xs, xs)
        self.home = np.stack([gx.ravel(), gy.ravel(), np.zeros(n * n)], axis=1).astype(np.float32)
        tri = []
        for j in range(n - 1):
            for i in range(n - 1):
                a = j * n + i
                tri += [a, a + 1, a + n + 1, a, a + n + 1, a + n]
        self.triangles = np.array(tri, dtype=np.uint32)
        self.depth, self.press_s, self.start_s, self.k = depth_m, press_s, start_s, stiffness
        self.second_tool = second_tool  # a second tool (id 1) held still above the mesh, its force zero
        self.sigma = size_m / 10
        self.centre = np.array([size_m * 0.05, size_m * 0.05, 0.0])
        # the face under the tool: the one whose centroid is nearest the centre
        cent = self.home[self.triangles.reshape(-1, 3)].mean(axis=1)
        self.face = int(np.argmin(np.linalg.norm(cent[:, :2] - self.centre[:2], axis=1)))
        # The board's patch as a host would download it: the faces touching the contact face's nodes, their
        # nodes, and the ring of nodes one face further out.
        tri3 = self.triangles.reshape(-1, 3)
        touching = np.isin(tri3, tri3[self.face]).any(axis=1)
        self.patch_faces = [self.face] + [int(f) for f in np.flatnonzero(touching) if f != self.face]
        self.patch_nodes = np.unique(tri3[self.patch_faces]).tolist()
        beyond = np.unique(tri3[np.isin(tri3, self.patch_nodes).any(axis=1)])
        self.ring_nodes = beyond[~np.isin(beyond, self.patch_nodes)].tolist()

    @property
    def node_count(self) -> int:
        return int(self.home.shape[0])

    def depth_at(self, t: float) -> float:
        s = (t - self.start_s) / self.press_s
        return self.depth * math.sin(math.pi * s) ** 2 if 0.0 < s < 1.0 else 0.0

    def positions(self, t: float) -> npt.NDArray[np.float32]:
        d = self.depth_at(t)
        r2 = ((self.home[:, :2] - self.centre[:2]) ** 2).sum(axis=1)
        out = self.home.copy()
        out[:, 2] -= (d * np.exp(-r2 / (2 * self.sigma ** 2))).astype(np.float32)
        return out

    def topology(self) -> dict[str, Any]:
        return {"object_id": 0, "name": "grid", "revision": 0, "node_count": self.node_count,
                "triangles": self.triangles.tolist(), "home_xyz": self.home.ravel().tolist()}

    def samples(self, t: float) -> list[tuple[str, dict[str, Any]]]:
        """The stream samples at t (topology not included), SI units, sim time = t."""
        d = self.depth_at(t)
        ns = int(t * 1e9)
        contact = d > 0
        tip = [float(self.centre[0]), float(self.centre[1]), -d if contact else 0.004]
        f = self.k * d
        vec = lambda v: {"x": float(v[0]), "y": float(v[1]), "z": float(v[2])}  # noqa: E731
        return [
            (TOPIC_MESH_POSITIONS, {"object_id": 0, "revision": 0, "sim_time_ns": ns,
                                    "xyz": self.positions(t).ravel().tolist()}),
            (TOPIC_TOOL_STATE, {"tool_id": 0, "sim_time_ns": ns, "point": vec(tip), "axis": vec([0, 0, 1]),
                                "jaw": 0.0, "in_contact": contact, "contact_face": self.face if contact else -1}),
            (TOPIC_FORCE, {"tool_id": 0, "sim_time_ns": ns, "force": vec([0, 0, f]), "normal": f, "bar": f}),
            *([(TOPIC_BOARD_PATCH, self.patch_sample(ns))] if contact else []),
            *([(TOPIC_TOOL_STATE, {"tool_id": 1, "sim_time_ns": ns, "point": vec([-0.02, -0.02, 0.01]),
                                   "axis": vec([0.3, 0.3, 0.9]), "jaw": 0.0, "in_contact": False,
                                   "contact_face": -1}),
               (TOPIC_FORCE, {"tool_id": 1, "sim_time_ns": ns, "force": vec([0, 0, 0]), "normal": 0.0, "bar": 0.0})]
              if self.second_tool else []),
            (TOPIC_DEVICE_STATUS, {"device_id": 0, "sim_time_ns": ns, "identity": "synthetic", "state": 3,
                                   "faults": 0, "loop_hz": 1000.0, "stream_hz": 100.0, "bus_load": 0.2,
                                   "link_up": True}),
        ]

    def patch_sample(self, ns: int) -> dict[str, Any]:
        return {"tool_id": 0, "sim_time_ns": ns, "patch_id": 1, "object_id": 0, "revision": 0,
                "contact_face": self.face, "faces": self.patch_faces, "nodes": self.patch_nodes,
                "ring_nodes": self.ring_nodes}

    def events(self) -> list[tuple[float, str, dict[str, Any]]]:
        """(t, topic, sample): contact at the start of the press, a cut at its middle, lost at its end."""
        def ev(t: float, topic: str, kind: str, **more: Any) -> tuple[float, str, dict[str, Any]]:
            base = {"tool_id": 0, "sim_time_ns": int(t * 1e9), "kind": kind, "object_id": 0, "face": self.face,
                    "point": {"x": float(self.centre[0]), "y": float(self.centre[1]), "z": 0.0}}
            return (t, topic, {**base, **more})
        mid = self.start_s + self.press_s / 2
        return [ev(self.start_s + 0.02, TOPIC_CONTACT_EVENT, "CONTACT_START"),
                ev(mid, TOPIC_CUT_EVENT, "CUT_START", faces_created=0, nodes_created=0),
                ev(self.start_s + self.press_s, TOPIC_CONTACT_EVENT, "CONTACT_LOST")]


def write_recording(path: Path, run: PressRun, seconds: float, rate_hz: float = 50.0) -> None:
    """The run as the recorder would have written it (wall_s = sim time)."""
    events = sorted(run.events(), key=lambda e: e[0])
    with path.open("w", encoding="utf-8") as out:
        write_record(out, TOPIC_MESH_TOPOLOGY, 0.0, run.topology())
        for k in range(int(seconds * rate_hz) + 1):
            t = k / rate_hz
            while events and events[0][0] <= t:
                te, topic, s = events.pop(0)
                write_record(out, topic, te, s)
            for topic, s in run.samples(t):
                write_record(out, topic, t, s)


class DdsPublisher:
    """Publishes a run's samples on DDS with the QoS the host offers (a stand-in for the host in tests)."""

    def __init__(self, domain_id: int) -> None:
        from cyclonedds.core import Policy, Qos
        from cyclonedds.pub import DataWriter
        from cyclonedds.topic import Topic
        from cyclonedds.util import duration

        from hapticsim.dds.listen import open_participant
        from hapticsim.dds.topics import TOPICS

        self.participant = open_participant(domain_id)
        qos = {"topology": Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.Durability.TransientLocal,
                               Policy.History.KeepLast(1)),
               "event": Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(64)),
               "stream": Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(1))}
        self.types = {name: typ for name, (typ, _) in TOPICS.items()}
        self.writers = {name: DataWriter(self.participant, Topic(self.participant, name, typ), qos=qos[kind])
                        for name, (typ, kind) in TOPICS.items()}

    def publish(self, topic: str, sample: dict[str, Any]) -> None:
        self.writers[topic].write(self.build(topic, sample))

    def build(self, topic: str, sample: dict[str, Any]) -> Any:
        import dataclasses
        import typing

        typ = self.types[topic]
        hints = typing.get_type_hints(typ)
        kw: dict[str, Any] = {}
        for f in dataclasses.fields(typ):
            v = sample[f.name]
            h = hints[f.name]
            if isinstance(v, dict):
                v = h(**v)
            elif isinstance(v, str) and isinstance(h, type) and hasattr(h, "__members__"):
                v = h[v]
            kw[f.name] = v
        return typ(**kw)
