"""List and read the simulator's DDS topics.

    python -m hapticsim.dds.listen [--domain N] [--seconds S] [--config FILE]

Subscribes to every topic of protocol/dds/hapticsim_topics.idl on the loopback-only configuration (unless
another is given), prints a line per topic with the number of samples and the newest one, and exits.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cyclonedds.core import Qos, Policy
from cyclonedds.domain import Domain, DomainParticipant
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from hapticsim import cliargs
from hapticsim.dds.topics import LOOPBACK_CONFIG, TOPICS


@dataclass
class TopicLog:
    name: str
    samples: list[Any] = field(default_factory=list)


def reader_qos(kind: str) -> Qos:
    """The QoS that matches what the publisher offers for a topic of this kind."""
    if kind == "topology":
        return Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.Durability.TransientLocal,
                   Policy.History.KeepLast(1))
    if kind == "event":
        return Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(64))
    return Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(8))


_domains: dict[int, Domain] = {}


def open_participant(domain_id: int, config: Path | None = None) -> DomainParticipant:
    """A participant on `domain_id` with the loopback configuration (or `config`); the domain is created once."""
    if domain_id not in _domains:
        xml = (config or LOOPBACK_CONFIG).read_text(encoding="utf-8")
        _domains[domain_id] = Domain(domain_id, xml)
    return DomainParticipant(domain_id)


def collect(domain_id: int, seconds: float, config: Path | None = None, keep: int = 1000) -> dict[str, TopicLog]:
    """Reads every topic for `seconds` and returns what arrived (at most `keep` samples per topic)."""
    participant = open_participant(domain_id, config)
    readers: dict[str, tuple[DataReader[Any], TopicLog]] = {}
    for name, (typ, kind) in TOPICS.items():
        topic = Topic(participant, name, typ)
        readers[name] = (DataReader(participant, topic, qos=reader_qos(kind)), TopicLog(name))
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        for reader, log in readers.values():
            for sample in reader.take(N=64):
                if len(log.samples) < keep:
                    log.samples.append(sample)
        time.sleep(0.005)
    return {name: log for name, (_, log) in readers.items()}


def main(argv: list[str] | None = None) -> int:
    ap = cliargs.Parser(prog="hapticsim.dds.listen", description=__doc__)
    ap.add_argument("--domain", type=cliargs.number(0, 230, integer=True), default=0, help="DDS domain id")
    ap.add_argument("--seconds", type=cliargs.number(0, 1e6, lo_open=True, unit="s"), default=3.0,
                    help="listening time (s)")
    ap.add_argument("--config", type=Path, default=None, help="Cyclone DDS XML (default: loopback only)")
    args = ap.parse_args(argv)
    print(f"listening on DDS domain {args.domain} for {args.seconds:.1f} s ...", flush=True)
    logs = collect(args.domain, args.seconds, args.config)
    for name, log in logs.items():
        newest = repr(log.samples[-1])[:120] if log.samples else "-"
        print(f"{name:28s} {len(log.samples):6d} samples  {newest}")
    return 0 if any(log.samples for log in logs.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
