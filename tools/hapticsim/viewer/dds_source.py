"""Feeds a Scene from the simulator's DDS topics on a background thread.

Readers use the QoS the host offers (hapticsim.dds.listen.reader_qos): streams are best effort, keep-last, so the
host never waits for the viewer. The positions reader keeps one sample per object (a page wants the newest
frame, and each sample read costs a copy of the whole mesh); its sequence arrives as a numpy view
(hapticsim.dds.topics.numeric_sequences), so the bridge never builds Python floats per node.
"""
from __future__ import annotations

import logging
import threading
import time
from pathlib import Path
from typing import Any

from cyclonedds.core import Policy, Qos
from cyclonedds.internal import InvalidSample
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

from hapticsim.dds.listen import open_participant, reader_qos
from hapticsim.dds.topics import TOPIC_MESH_POSITIONS, TOPICS

from .scene import Scene

log = logging.getLogger("hapticsim.viewer.dds")


class DdsSource:
    def __init__(self, scene: Scene, domain_id: int, config: Path | None = None, poll_s: float = 0.002) -> None:
        self.scene = scene
        participant = open_participant(domain_id, config)
        self.readers: dict[str, DataReader[Any]] = {}
        for name, (typ, kind) in TOPICS.items():
            qos = reader_qos(kind)
            if name == TOPIC_MESH_POSITIONS:
                qos = Qos(Policy.History.KeepLast(1), base=qos)
            self.readers[name] = DataReader(participant, Topic(participant, name, typ), qos=qos)
        self.apply_s = 0.0       # time spent taking and applying position samples (the bench's bridge cost)
        self.applied = 0
        self.poll_s = poll_s
        self.samples = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True, name="viewer-dds")

    def start(self) -> "DdsSource":
        self._thread.start()
        return self

    def poll(self) -> int:
        """Takes what has arrived into the scene; the number of samples taken."""
        n = 0
        for name, reader in self.readers.items():
            t0 = time.perf_counter()
            # An invalid sample only tells of a gone writer (dispose, unregister): no data to apply.
            samples = [s for s in reader.take(N=256) if not isinstance(s, InvalidSample)]
            if not samples:
                continue
            n += len(samples)
            stamp = time.time() * 1e3
            if name == TOPIC_MESH_POSITIONS:
                newest: dict[int, Any] = {}
                for s in samples:
                    newest[int(s.object_id)] = s
                samples = list(newest.values())
            for s in samples:
                self.scene.apply(name, s, stamp)
            if name == TOPIC_MESH_POSITIONS:
                self.apply_s += time.perf_counter() - t0
                self.applied += len(samples)
        self.samples += n
        return n

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                if self.poll() == 0:
                    self._stop.wait(self.poll_s)
            except Exception:  # noqa: BLE001 - a malformed sample is logged, the view goes on
                log.exception("DDS sample not applied")
                self._stop.wait(0.1)

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(5.0)
