"""Replay of a recording (hapticsim.dds.record_format, the recorder's run.jsonl) in the viewer's page.

The recording is read once: every record is parsed into what the live scene would hold after it, so a page's
cursor at time t (the recording's wall_s axis) is a snapshot made by bisection per stream: the newest topology,
positions, tool, force and device status at or before t and the events up to t. Each page has its own cursor
(play, pause, seek, speed); the event marks of the timeline are sent once in the hello.
"""
from __future__ import annotations

import bisect
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hapticsim.dds.record_format import read_records
from hapticsim.dds.topics import (TOPIC_BOARD_PATCH, TOPIC_CONTACT_EVENT, TOPIC_CUT_EVENT, TOPIC_DEVICE_STATUS, TOPIC_FORCE,
                                  TOPIC_MESH_POSITIONS, TOPIC_MESH_TOPOLOGY, TOPIC_TOOL_STATE, TOPICS)

from .scene import Scene, Snapshot


@dataclass
class Stream:
    times: list[float] = field(default_factory=list)
    values: list[Any] = field(default_factory=list)

    def at(self, t: float) -> Any:
        i = bisect.bisect_right(self.times, t) - 1
        return self.values[i] if i >= 0 else None


_KEYS = {TOPIC_MESH_TOPOLOGY: "object_id", TOPIC_MESH_POSITIONS: "object_id", TOPIC_TOOL_STATE: "tool_id",
         TOPIC_FORCE: "tool_id", TOPIC_DEVICE_STATUS: "device_id", TOPIC_BOARD_PATCH: "tool_id"}


class Recording:
    def __init__(self, path: Path) -> None:
        self.path = path
        self.streams: dict[tuple[str, int], Stream] = {}
        self.event_times: list[float] = []
        self.events: list[tuple[int, dict[str, Any]]] = []
        self.sim_times = Stream()
        scratch = Scene()
        t0: float | None = None
        n = 0
        for topic, wall_s, sample in read_records(path):
            if topic not in TOPICS:
                continue
            t0 = wall_s if t0 is None else t0
            t = wall_s - t0
            n += 1
            scratch.apply(topic, sample, 0.0)
            if topic in (TOPIC_CONTACT_EVENT, TOPIC_CUT_EVENT):
                seq, ev = scratch.events[-1]
                ev["wall_s"] = round(t, 6)
                self.events.append((n, ev))
                self.event_times.append(t)
                continue
            key = int(sample[_KEYS[topic]])
            value: Any
            if topic == TOPIC_MESH_TOPOLOGY:
                value = scratch.topology[key]
                value.seq = n
            elif topic == TOPIC_MESH_POSITIONS:
                value = scratch.positions[key]
                value.seq = n
                self.sim_times.times.append(t)
                self.sim_times.values.append(value.sim_time_s)
            elif topic == TOPIC_TOOL_STATE:
                value = scratch.tools[key]
            elif topic == TOPIC_FORCE:
                value = scratch.forces[key]
            elif topic == TOPIC_BOARD_PATCH:
                value = scratch.patches[key]
            else:
                value = scratch.device
            st = self.streams.setdefault((topic, key), Stream())
            st.times.append(t)
            st.values.append(value)
        self.duration = max((s.times[-1] for s in self.streams.values() if s.times), default=0.0)
        self.duration = max([self.duration, *self.event_times])

    def marks(self) -> list[dict[str, Any]]:
        return [{"t": ev["wall_s"], "topic": ev["topic"], "kind": ev["kind"]} for _, ev in self.events]

    def snapshot(self, t: float, events_after: int = 0) -> Snapshot:
        snap = Snapshot({}, {}, {}, {}, None, 0.0, [])
        for (topic, key), st in self.streams.items():
            v = st.at(t)
            if v is None:
                continue
            if topic == TOPIC_MESH_TOPOLOGY:
                snap.topology[key] = v
            elif topic == TOPIC_MESH_POSITIONS:
                snap.positions[key] = v
            elif topic == TOPIC_TOOL_STATE:
                snap.tools[key] = v
            elif topic == TOPIC_FORCE:
                snap.forces[key] = v
            elif topic == TOPIC_BOARD_PATCH:
                snap.patches[key] = v
            else:
                snap.device = v
        snap.sim_time_s = float(self.sim_times.at(t) or 0.0)
        upto = bisect.bisect_right(self.event_times, t)
        snap.events = [e for e in self.events[:upto] if e[0] > events_after]
        return snap

    def event_seq_at(self, t: float) -> int:
        """The sequence number of the last event at or before t (a page that seeks has seen those)."""
        upto = bisect.bisect_right(self.event_times, t)
        return self.events[upto - 1][0] if upto else 0
