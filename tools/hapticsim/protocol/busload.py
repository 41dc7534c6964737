"""Bus-load calculator: the share of bus time each profile's streams take, with worst-case bit stuffing.

Frame lengths come from the project's one frame-time model, protocol/include/protocol/frame_timing.hpp, through
the table its tool prints (protocol/generated/frame_bits.json, regenerated with `protocol_frame_table` and checked
fresh by ctest and tools/ci.d/10-protocol.sh): worst-case bits of a standard-id data frame per data length, for
classic CAN (all at the nominal rate) and CAN FD with bit rate switch (nominal and data phase).

Run `python -m hapticsim.protocol.busload` for the table of every profile (the same table is in protocol/README.md).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Optional, Sequence

from hapticsim import cliargs

FD_LENGTHS = (0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64)
MF_HEADER = 3  # transfer id (1) + frame index (2) in every frame of a multi-frame transfer
MF_START_EXTRA = 2  # total length in frame 0
MF_CRC = 2


def fd_round_up(n: int) -> int:
    for x in FD_LENGTHS:
        if x >= n:
            return x
    raise ValueError(f"CAN FD frame holds at most 64 bytes, got {n}")


FRAME_BITS_TABLE = Path(__file__).resolve().parents[3] / "protocol" / "generated" / "frame_bits.json"
_BITS = json.loads(FRAME_BITS_TABLE.read_text())
_CLASSIC_BITS: tuple[int, ...] = tuple(_BITS["classic"]["nominal_bits"])
_FD_BITS: tuple[tuple[int, int], ...] = tuple(zip(_BITS["fd_brs"]["nominal_bits"], _BITS["fd_brs"]["data_bits"]))


def classic_frame_bits(n: int) -> int:
    """Worst-case bits of a classic frame with n data bytes (0..8), intermission included."""
    if not 0 <= n <= 8:
        raise ValueError(f"classic CAN frame holds 0..8 bytes, got {n}")
    return _CLASSIC_BITS[n]


def fd_frame_bits(n: int) -> tuple[int, int]:
    """(bits at the nominal rate, bits at the data rate) of a CAN FD frame with bit rate switch and n data bytes
    (n a valid length), worst-case stuffing, intermission included."""
    if n not in FD_LENGTHS:
        raise ValueError(f"{n} is not a CAN FD data length (expected one of {FD_LENGTHS})")
    return _FD_BITS[n]


def frame_time_us(n: int, fd: bool, nominal_bitrate: float, data_bitrate: float) -> float:
    if fd:
        nom, dat = fd_frame_bits(n)
        return 1e6 * (nom / nominal_bitrate + dat / data_bitrate)
    return 1e6 * classic_frame_bits(n) / nominal_bitrate


def frame_lengths(payload: int, multi: bool, fd: bool) -> list[int]:
    """Data lengths of the frames carrying one message payload (same rule as the codec's segmentation)."""
    cap = 64 if fd else 8
    if not multi:
        return [fd_round_up(payload) if fd else payload]
    stream = MF_START_EXTRA + payload + MF_CRC
    per = cap - MF_HEADER
    count = max(1, math.ceil(stream / per))
    last = stream - per * (count - 1)
    return [cap] * (count - 1) + [fd_round_up(MF_HEADER + last) if fd else MF_HEADER + last]


@dataclass(frozen=True)
class MessageShape:
    """Size facts of one message: fixed bytes, and for a node stream the bytes per node and nodes per message."""

    name: str
    max_size: int
    multi_frame: bool
    stream_header: int = 0
    stream_item: int = 0
    stream_max: int = 0


@dataclass(frozen=True)
class LoadRow:
    message: str
    rate: float
    frames: int  # frames per second
    bytes_per_s: int
    us_per_s: float

    @property
    def load(self) -> float:
        return self.us_per_s / 1e6


def message_sizes(shape: MessageShape, nodes: Optional[int]) -> list[int]:
    """Payload sizes of the messages sent per update (node streams are split into slices)."""
    if nodes is None or shape.stream_item == 0:
        return [shape.max_size]
    sizes: list[int] = []
    left = nodes
    while left > 0:
        k = min(left, shape.stream_max)
        sizes.append(shape.stream_header + shape.stream_item * k)
        left -= k
    return sizes or [shape.stream_header]


def profile_load(profile: Mapping[str, object], shapes: Mapping[str, MessageShape]) -> list[LoadRow]:
    fd = bool(profile["fd"])
    nominal = float(profile["nominal_bitrate"])  # type: ignore[arg-type]
    data = float(profile["data_bitrate"])  # type: ignore[arg-type]
    rates: Mapping[str, float] = profile["rates"]  # type: ignore[assignment]
    nodes: Mapping[str, int] = profile.get("nodes", {})  # type: ignore[assignment]
    cap = 64 if fd else 8
    rows: list[LoadRow] = []
    for name, rate in rates.items():
        shape = shapes[name]
        us = 0.0
        frames = 0
        nbytes = 0
        for size in message_sizes(shape, nodes.get(name)):
            multi = shape.multi_frame or shape.max_size > cap
            for n in frame_lengths(size, multi, fd):
                us += frame_time_us(n, fd, nominal, data)
                frames += 1
                nbytes += n
        rows.append(LoadRow(name, rate, round(frames * rate), round(nbytes * rate), us * rate))
    return rows


def burst_time_ms(size: int, profile: Mapping[str, object]) -> float:
    """Bus time of one multi-frame message of `size` bytes alone on the bus (e.g. a full patch download)."""
    fd = bool(profile["fd"])
    nominal = float(profile["nominal_bitrate"])  # type: ignore[arg-type]
    data = float(profile["data_bitrate"])  # type: ignore[arg-type]
    return sum(frame_time_us(n, fd, nominal, data) for n in frame_lengths(size, True, fd)) / 1e3


def shapes_from_messages(messages: Mapping[int, type]) -> dict[str, MessageShape]:
    """MessageShape of every generated message class (from its LAYOUT)."""
    out: dict[str, MessageShape] = {}
    for cls in messages.values():
        arrays = [f for f in cls.LAYOUT if f.kind == "array"]  # type: ignore[attr-defined]
        header = sum(f.size for f in cls.LAYOUT if f.kind != "array" and not f.if_feature)  # type: ignore[attr-defined]
        if len(arrays) == 1:
            a = arrays[0]
            out[cls.NAME] = MessageShape(cls.NAME, cls.MAX_SIZE, cls.MULTI_FRAME, header, a.of.SIZE, a.max)  # type: ignore[attr-defined]
        else:
            out[cls.NAME] = MessageShape(cls.NAME, cls.MAX_SIZE, cls.MULTI_FRAME)  # type: ignore[attr-defined]
    return out


def markdown_table(profile_name: str, profile: Mapping[str, object], shapes: Mapping[str, MessageShape],
                   burst: Sequence[tuple[str, int]] = ()) -> str:
    rows = profile_load(profile, shapes)
    nodes: Mapping[str, int] = profile.get("nodes", {})  # type: ignore[assignment]
    lines = [f"**{profile_name}**: {profile['doc']}, load limit {float(profile['load_limit']) * 100:.0f} %",  # type: ignore[arg-type]
             "",
             "| message | rate (Hz) | nodes/update | frames/s | bytes/s | bus time (us/s) | load (%) |",
             "|---|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        n = nodes.get(r.message)
        lines.append(f"| {r.message} | {r.rate:g} | {n if n is not None else ''} | {r.frames} | {r.bytes_per_s} | "
                     f"{r.us_per_s:.0f} | {r.load * 100:.2f} |")
    total = sum(r.load for r in rows)
    lines.append(f"| **total** | | | {sum(r.frames for r in rows)} | {sum(r.bytes_per_s for r in rows)} | "
                 f"{sum(r.us_per_s for r in rows):.0f} | **{total * 100:.2f}** |")
    for name, size in burst:
        lines.append("")
        lines.append(f"A full-capacity {name} ({size} B, {len(frame_lengths(size, True, bool(profile['fd'])))} frames) "
                     f"occupies the bus for {burst_time_ms(size, profile):.2f} ms.")
    return "\n".join(lines)


def main(argv: Optional[Sequence[str]] = None) -> int:
    from hapticsim.protocol import _spec

    ap = cliargs.Parser(prog="hapticsim.protocol.busload", description="CAN bus load of the protocol profiles (worst-case bit stuffing)")
    ap.add_argument("--profile", choices=sorted(_spec.PROFILES), help="only this profile")
    args = ap.parse_args(argv)
    shapes = shapes_from_messages(_spec.MESSAGES)
    status = 0
    for name, prof in _spec.PROFILES.items():
        if args.profile and name != args.profile:
            continue
        print(markdown_table(name, prof, shapes))
        total = sum(r.load for r in profile_load(prof, shapes))
        limit = float(prof["load_limit"])  # type: ignore[arg-type]
        print(f"\n{name}: {total * 100:.2f} % of the bus, limit {limit * 100:.0f} %: {'ok' if total <= limit else 'OVER'}\n")
        if total > limit:
            status = 1
    return status


if __name__ == "__main__":
    raise SystemExit(main())
