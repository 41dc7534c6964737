"""Record every simulator topic to a JSON-lines file (format: hapticsim.dds.record_format).

    python -m hapticsim.dds.recorder --out run.jsonl [--domain N] [--seconds S]
"""

from __future__ import annotations

import signal
import sys
import threading
import time
from pathlib import Path
from typing import Any

from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

from hapticsim import cliargs
from hapticsim.dds.listen import open_participant, reader_qos
from hapticsim.dds.record_format import write_record
from hapticsim.dds.topics import TOPICS


def record(out_path: Path, domain_id: int, seconds: float, config: Path | None = None,
           progress: bool = True) -> dict[str, int]:
    """Writes every sample that arrives within `seconds` to `out_path`; returns the count per topic."""
    participant = open_participant(domain_id, config)
    readers: dict[str, DataReader[Any]] = {}
    for name, (typ, kind) in TOPICS.items():
        readers[name] = DataReader(participant, Topic(participant, name, typ), qos=reader_qos(kind))
    counts = {name: 0 for name in TOPICS}
    stop = False

    def on_signal(_sig: int, _frame: object) -> None:
        nonlocal stop
        stop = True

    # Signal handlers can only be installed from the main thread; elsewhere the caller stops us by time.
    in_main = threading.current_thread() is threading.main_thread()
    old = signal.signal(signal.SIGINT, on_signal) if in_main else None
    start = time.monotonic()
    last_print = start
    try:
        with out_path.open("w", encoding="utf-8") as out:
            while not stop and time.monotonic() - start < seconds:
                for name, reader in readers.items():
                    for sample in reader.take(N=256):
                        write_record(out, name, time.monotonic() - start, sample)
                        counts[name] += 1
                now = time.monotonic()
                if progress and now - last_print > 1.0:
                    last_print = now
                    print(f"\r[recorder] {now - start:6.1f} s  {sum(counts.values()):8d} samples", end="", flush=True)
                time.sleep(0.002)
    finally:
        if in_main:
            signal.signal(signal.SIGINT, old)
    if progress:
        print()
    return counts


def main(argv: list[str] | None = None) -> int:
    ap = cliargs.Parser(prog="hapticsim.dds.recorder", description=__doc__)
    ap.add_argument("--out", type=Path, required=True, help="the recording file to write")
    ap.add_argument("--domain", type=cliargs.number(0, 230, integer=True), default=0, help="DDS domain id")
    ap.add_argument("--seconds", type=cliargs.number(0, 1e7, lo_open=True, unit="s"), default=3600.0,
                    help="recording time (s)")
    ap.add_argument("--config", type=Path, default=None)
    args = ap.parse_args(argv)
    counts = record(args.out, args.domain, args.seconds, args.config)
    for name, n in counts.items():
        print(f"{name:28s} {n:8d}")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
