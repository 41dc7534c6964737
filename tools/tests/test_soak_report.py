"""The soak's verdicts: a leak, a latency that climbs and a counter that stalls are not flat; steady series are."""
from __future__ import annotations

from pathlib import Path

from hapticsim.soak.report import Sample, markdown, plot, verdicts


def series(n: int, rss: list[float], p99: list[float], rings_per_window: list[float]) -> list[Sample]:
    out, total = [], 0.0
    for i in range(n):
        total += rings_per_window[i]
        out.append(Sample(60.0 * (i + 1), {"host_rss_kib": rss[i], "latency_p99_ms": p99[i]}, {"host_rings": total}))
    return out


def by_name(samples: list[Sample]) -> dict[str, bool]:
    return {v.name: v.flat for v in verdicts(samples, warmup=1)}


def test_steady_series_are_flat() -> None:
    n = 30
    s = series(n, [50_000.0 + (i % 3) * 100 for i in range(n)], [2.0 + 0.1 * (i % 2) for i in range(n)],
               [3000.0 + (i % 5) for i in range(n)])
    assert by_name(s) == {"host_rss_kib": True, "latency_p99_ms": True, "host_rings per window": True}


def test_a_leak_a_climbing_latency_and_a_stalled_counter_are_not_flat(tmp_path: Path) -> None:
    n = 30
    s = series(n, [50_000.0 + 400.0 * i for i in range(n)], [2.0 + 0.3 * i for i in range(n)],
               [3000.0 if i < 15 else 100.0 for i in range(n)])
    assert by_name(s) == {"host_rss_kib": False, "latency_p99_ms": False, "host_rings per window": False}
    md = markdown(s, verdicts(s, 1), ["header"], 60.0, "soak.png")
    assert "All flat: **no**" in md and "| host_rss_kib |" in md and "+host_rings" in md
    plot(s, tmp_path / "soak.png")
    assert (tmp_path / "soak.png").stat().st_size > 0


def test_a_handshake_without_a_cause_fails_the_soak() -> None:
    from hapticsim.soak.runner import handshake_causes, handshakes_explained

    named = {"handshakes": 18, "rehandshakes_fault": 16, "rehandshakes_reidentified": 1, "rehandshake_fault_bits": 1}
    assert handshakes_explained(named)
    assert "16 after a board fault" in handshake_causes(named) and "watchdog_expired" in handshake_causes(named)
    unnamed = {"handshakes": 18, "rehandshakes_fault": 16}  # one handshake the host cannot account for
    assert not handshakes_explained(unnamed)
    assert "has a cause: **no**" in handshake_causes(unnamed)
