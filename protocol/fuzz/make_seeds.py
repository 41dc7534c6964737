#!/usr/bin/env python3
"""Writes a libFuzzer seed corpus from the shared test vectors (one file per vector, in the input layout that
fuzz_frames.cpp parses), so the fuzzer starts from complete, CRC-correct transfers instead of random bytes.

    python protocol/fuzz/make_seeds.py OUT_DIR
"""

from __future__ import annotations

import sys
import tomllib
from pathlib import Path

from hapticsim import protocol as p

VECTORS = Path(__file__).resolve().parents[1] / "vectors" / "vectors.toml"


def main() -> int:
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    out = Path(sys.argv[1])
    out.mkdir(parents=True, exist_ok=True)
    ids = sorted(p.MESSAGES)  # the order of kMessageIds
    with VECTORS.open("rb") as f:
        vectors = tomllib.load(f)["vector"]
    for v in vectors:
        blob = bytearray([1 if v["profile"] == "classic" else 0])
        for frame in v["frames"]:
            can_id, hexdata = frame.split("#")
            data = bytes.fromhex(hexdata)
            blob += bytes([ids.index(int(can_id, 16)), len(data), 1]) + data
        (out / f"{v['name']}.bin").write_bytes(bytes(blob))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
