"""Python codec throughput in frames per second, against a baseline timed in the same run: one hand-written
struct.unpack of the same tool_state bytes (the floor for any Python decoder).

    python -m hapticsim.protocol.bench [--seconds 0.5]
"""

from __future__ import annotations

import struct
import time
from typing import Callable, Optional, Sequence

from hapticsim import cliargs
from hapticsim import protocol as p
from hapticsim.protocol import node_stream


def _rate(fn: Callable[[], int], seconds: float) -> float:
    """Frames per second of fn() (which returns the frames it handled), best of 3 windows."""
    best = 0.0
    for _ in range(3):
        frames = 0
        t0 = time.perf_counter()
        while True:
            frames += fn()
            dt = time.perf_counter() - t0
            if dt >= seconds / 3:
                break
        best = max(best, frames / dt)
    return best


def rows(seconds: float = 0.6) -> list[tuple[str, float]]:
    ts = p.ToolState(tool=0, tick=123456, point=(0.01, -0.02, 0.1), axis=(0.0, 0.6, -0.8), jaw=0.2)
    (ts_id, ts_data), = p.encode(ts)
    raw = struct.Struct("<BBI3h3hh")
    ps, = node_stream.patch_state_slices(1, 2, 3, [(0.001, -0.0005, 0.0002)] * 19)
    (ps_id, ps_data), = p.encode(ps)
    patch = p.PatchDownload(nodes=[p.PatchNode(pos=(0.001, 0.0, 0.0), mass=0.001)] * 32,
                            springs=[p.PatchSpring(a=0, b=1, k_s=100.0, k_d=0.1, rest=0.001)] * 128,
                            faces=[p.PatchFace(n=(0, 1, 2))] * 64, ring=[p.RingNode(node=1)] * 32)
    pd_frames = p.encode(patch)

    def reassemble() -> int:
        r = p.Reassembler("fd")
        for can_id, data in pd_frames:
            r.feed(can_id, data, 0.0)
        return len(pd_frames)

    out = [
        ("baseline: struct.unpack of tool_state bytes", _rate(lambda: (raw.unpack(ts_data), 1)[1], seconds)),
        ("encode tool_state", _rate(lambda: len(p.encode(ts)), seconds)),
        ("decode tool_state", _rate(lambda: (p.decode_frame(ts_id, ts_data), 1)[1], seconds)),
        ("encode patch_state (19 nodes)", _rate(lambda: len(p.encode(ps)), seconds)),
        ("decode patch_state (19 nodes)", _rate(lambda: (p.decode_frame(ps_id, ps_data), 1)[1], seconds)),
        (f"encode patch_download ({len(pd_frames)} FD frames)", _rate(lambda: len(p.encode(patch)), seconds)),
        ("reassemble+decode patch_download", _rate(reassemble, seconds)),
    ]
    return out


def main(argv: Optional[Sequence[str]] = None) -> int:
    ap = cliargs.Parser(prog="hapticsim.protocol.bench", description=__doc__)
    ap.add_argument("--seconds", type=cliargs.number(0, 600, lo_open=True, unit="s"), default=0.6,
                    help="measuring time per case (s)")
    args = ap.parse_args(argv)
    table = rows(args.seconds)
    base = table[0][1]
    print(f"{'case':48} {'frames/s':>12} {'vs baseline':>12}")
    for name, rate in table:
        print(f"{name:48} {rate:12.0f} {rate / base:12.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
