"""The reference codec's view of hostile traffic, for the hostile-peer tests of every device and of the host.

`refused(frames)` is how many frames of a sequence the project's Python codec refuses when fed in order to a fresh
reassembler: what a peer must count as rejected (a duplicated part is not a refusal: CAN retransmits). The
[[reject]] tables of protocol/vectors/vectors.toml are well-framed messages with a field out of spec.
"""
from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from hapticsim.protocol import _spec
from hapticsim.protocol.transport import Reassembler
from hapticsim.protocol.wire import CodecError

VECTORS = Path(__file__).resolve().parents[3] / "protocol" / "vectors" / "vectors.toml"
Frames = list[tuple[int, bytes]]


def refused(frames: Frames, profile: str = "fd") -> int:
    r = Reassembler(profile)
    n = 0
    for can_id, data in frames:
        try:
            r.feed(can_id, data, 0.0)
        except CodecError:
            n += 1
    return n


def reject_vectors(direction: str, profile: str = "fd") -> list[dict[str, Any]]:
    """The [[reject]] tables of messages going in `direction` (h2b or b2h) in `profile`."""
    with VECTORS.open("rb") as f:
        table = tomllib.load(f)["reject"]
    return [v for v in table if v["profile"] == profile and _spec.MESSAGES_BY_NAME[v["message"]].DIR == direction]


def vector_frames(v: dict[str, Any]) -> Frames:
    """A vector's frames ("ID#HEX" each) as (id, data)."""
    return [(int(i, 16), bytes.fromhex(d)) for i, d in (s.split("#") for s in v["frames"])]
