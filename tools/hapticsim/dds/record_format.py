"""The recording format shared by the recorder, the viewer and the report: JSON lines, one sample each.

    {"topic": "hapticsim_force", "wall_s": 12.345, "sample": {...fields of the IDL type...}}

Enumerations are written by name; nested structs as objects.
"""

from __future__ import annotations

import dataclasses
import enum
import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any, TextIO

import numpy as np


def to_plain(value: Any) -> Any:
    """An IDL sample (dataclass) as plain JSON-able data."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: to_plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, enum.Enum):
        return value.name
    if isinstance(value, np.ndarray):  # the numeric sequences (topics.numeric_sequences)
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return [to_plain(v) for v in value]
    return value


def write_record(out: TextIO, topic: str, wall_s: float, sample: Any) -> None:
    out.write(json.dumps({"topic": topic, "wall_s": round(wall_s, 6), "sample": to_plain(sample)}) + "\n")


class RecordingError(ValueError):
    """A recording file that is not in the format above; the message names the file and line."""


def read_records(path: Path) -> Iterator[tuple[str, float, dict[str, Any]]]:
    with path.open(encoding="utf-8") as f:
        for lineno, line in enumerate(f, start=1):
            if not line.strip():
                continue
            try:
                rec = json.loads(line)
                yield str(rec["topic"]), float(rec["wall_s"]), dict(rec["sample"])
            except (json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
                raise RecordingError(f"{path}:{lineno}: not a recording line ({exc}); expected "
                                     '{"topic": ..., "wall_s": ..., "sample": {...}}') from exc
