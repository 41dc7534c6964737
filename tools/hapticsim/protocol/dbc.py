"""cantools on the generated DBC (protocol/generated/hapticsim.dbc) for the frames of either profile.

The DBC describes every message with its CAN FD single-frame layout. What one frame cannot show, this decoder
joins first: the classic profile's multi-frame transfers (every message longer than 8 bytes) and patch_download
on both profiles, whose frames the DBC describes only by their transfer header and frame 0's head. Then the
payload is decoded by cantools, so a third-party tool sees the signal names, scales and ranges of the DBC:

    from hapticsim.protocol.dbc import DbcDecoder
    dec = DbcDecoder("classic")                       # or "fd"; one per bus
    sig = dec.feed(can_id, data, timestamp)           # {"point_0": 0.01, ...} when a message completes, else None

Variable-length messages (patch_state, ring_update with fewer nodes than their capacity) decode with
allow_truncated=True: the signals of the absent nodes are missing from the result. A register value whose id
the DBC does not know (the ids are open, protocol/README.md) has no value signal: the other signals are
returned. patch_download's payload has arrays and optional fields no DBC layout can hold: its fields come from
the project's codec under the DBC's naming (`nodes_3_home_k_s`, and the counts as `node_count`). Every payload is checked by the project's codec
first, so an out-of-spec message raises CodecError as with the Reassembler.
"""
from __future__ import annotations

import copy
from pathlib import Path
from typing import Any, Optional

from . import _spec
from .codec import decode_payload
from .flat import flatten
from .transport import Reassembler

DBC_PATH = Path(__file__).resolve().parents[3] / "protocol" / "generated" / "hapticsim.dbc"


def dbc_name(flat_key: str) -> str:
    """The DBC signal name of a hapticsim.protocol.flat key: nodes[3].d[1] -> nodes_3_d_1."""
    return flat_key.replace("].", "_").replace("[", "_").replace("]", "")


class DbcDecoder:
    """feed(can_id, data, timestamp) -> {signal: value} when a message completes, else None.

    `timeout`: the reassembly timeout, in the timestamps' unit (s). Raises CodecError as Reassembler.feed does."""

    def __init__(self, profile: str = "fd", dbc: Path | str = DBC_PATH, timeout: float = 0.05) -> None:
        import cantools  # a test and tool dependency (tools/requirements.txt), not one of the codec

        self.db = cantools.database.load_file(str(dbc))
        self._decode_error = cantools.database.errors.DecodeError
        self._rx = {"h2b": Reassembler(profile, timeout), "b2h": Reassembler(profile, timeout)}
        self._plain_cache: dict[int, Any] = {}

    def feed(self, can_id: int, data: bytes, timestamp: float) -> Optional[dict[str, Any]]:
        cls = _spec.MESSAGES.get(can_id)
        rx = self._rx[cls.DIR] if cls is not None else self._rx["h2b"]  # an unknown id: its CodecError
        payload = rx.feed_payload(can_id, data, timestamp)
        if payload is None:
            return None
        msg = decode_payload(can_id, payload)
        if cls.MULTI_FRAME:  # type: ignore[union-attr]
            out: dict[str, Any] = {dbc_name(k): v for k, v in flatten(msg).items()}
            for f in cls.LAYOUT:  # type: ignore[union-attr]
                if f.kind == "array":
                    out[f.count_field] = len(getattr(msg, f.name))  # as in frame 0's head signals
            return out
        m = self.db.get_message_by_frame_id(can_id)
        try:
            return dict(m.decode(payload, decode_choices=False, allow_truncated=True))
        except self._decode_error:
            # A multiplexer value the DBC has no signals for (an unknown register id): the plain signals.
            return dict(self._plain(m).decode(payload, decode_choices=False, allow_truncated=True))

    def _plain(self, m: Any) -> Any:
        """The message without its multiplexed signals (its multiplexer a plain signal), built once per id."""
        if m.frame_id not in self._plain_cache:
            signals = [copy.copy(s) for s in m.signals if not s.multiplexer_ids]
            for s in signals:
                s.is_multiplexer = False
            self._plain_cache[m.frame_id] = type(m)(frame_id=m.frame_id, name=m.name, length=m.length,
                                                    signals=signals, is_fd=m.is_fd)
        return self._plain_cache[m.frame_id]
