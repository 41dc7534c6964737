"""The soak's samples, the flatness verdicts and the report (Markdown table and a PNG of the series over time).

A sample is taken every --sample-s seconds. Levels (memory, latency percentiles of the sample's window) and
cumulative counters are recorded; a counter's series is its increase per sample window. A series is *flat* when
its later part does not drift from its earlier part, judged after the warm-up samples:

- memory: the least-squares slope over the whole series, projected over its span, stays within
  max(MEM_REL x mean, MEM_ABS_KIB): a leak grows linearly, a working set that has settled does not;
- a latency percentile: the median of the last third is at most LAT_FACTOR x the first third's plus LAT_ABS_MS;
- a counter's increase per window: the mean of the last third is within RATE_REL of the first third's (or both
  are below RATE_FLOOR per window: a counter that stays at about nothing is flat).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from statistics import fmean, median

MEM_REL = 0.01
MEM_ABS_KIB = 1024.0
LAT_FACTOR = 1.5
LAT_ABS_MS = 0.5
RATE_REL = 0.30
RATE_FLOOR = 5.0


@dataclass
class Sample:
    t_s: float
    levels: dict[str, float] = field(default_factory=dict)    # memory (KiB), latency (ms), bus load, peak force
    counters: dict[str, float] = field(default_factory=dict)  # cumulative since the start


@dataclass
class Verdict:
    name: str
    kind: str            # "memory", "latency", "rate", "peak"
    first: float         # the early part's figure (mean, median, or the first value for memory)
    last: float
    flat: bool
    note: str


def _thirds(v: list[float]) -> tuple[list[float], list[float]]:
    k = max(1, len(v) // 3)
    return v[:k], v[-k:]


def slope(ts: list[float], v: list[float]) -> float:
    """Least-squares slope of v against ts (0 for fewer than two points)."""
    if len(v) < 2:
        return 0.0
    mt, mv = fmean(ts), fmean(v)
    den = sum((t - mt) ** 2 for t in ts)
    return 0.0 if den == 0 else sum((t - mt) * (x - mv) for t, x in zip(ts, v)) / den


def judge_memory(name: str, ts: list[float], v: list[float]) -> Verdict:
    growth = slope(ts, v) * (ts[-1] - ts[0]) if len(ts) > 1 else 0.0
    bound = max(MEM_REL * fmean(v), MEM_ABS_KIB) if v else MEM_ABS_KIB
    return Verdict(name, "memory", v[0] if v else math.nan, v[-1] if v else math.nan, abs(growth) <= bound,
                   f"trend {growth / 1024:+.1f} MiB over the run (bound {bound / 1024:.1f} MiB)")


def judge_latency(name: str, v: list[float]) -> Verdict:
    finite = [x for x in v if math.isfinite(x)]
    if len(finite) < 2:
        return Verdict(name, "latency", math.nan, math.nan, False, "too few windows with samples")
    a, b = _thirds(finite)
    ma, mb = median(a), median(b)
    return Verdict(name, "latency", ma, mb, mb <= LAT_FACTOR * ma + LAT_ABS_MS,
                   f"last third at most {LAT_FACTOR:g} x the first + {LAT_ABS_MS:g} ms")


def judge_rate(name: str, v: list[float]) -> Verdict:
    if len(v) < 2:
        return Verdict(name, "rate", math.nan, math.nan, False, "too few windows")
    a, b = _thirds(v)
    ma, mb = fmean(a), fmean(b)
    if max(abs(ma), abs(mb)) < RATE_FLOOR:
        return Verdict(name, "rate", ma, mb, True, f"below {RATE_FLOOR:g} per window throughout")
    return Verdict(name, "rate", ma, mb, abs(mb - ma) <= RATE_REL * max(abs(ma), abs(mb)),
                   f"last third within {RATE_REL:.0%} of the first")


def increments(samples: list[Sample], key: str) -> list[float]:
    """A cumulative counter's increase over each window (the first window from zero)."""
    out, prev = [], 0.0
    for s in samples:
        x = s.counters.get(key, math.nan)
        out.append(x - prev)
        prev = x
    return out


def verdicts(samples: list[Sample], warmup: int) -> list[Verdict]:
    steady = samples[warmup:] if len(samples) > warmup + 1 else samples
    ts = [s.t_s for s in steady]
    names_l = sorted({k for s in samples for k in s.levels})
    names_c = sorted({k for s in samples for k in s.counters})
    out: list[Verdict] = []
    for k in names_l:
        v = [s.levels.get(k, math.nan) for s in steady]
        if k.endswith("_rss_kib"):
            out.append(judge_memory(k, ts, v))
        elif k.startswith("latency_"):
            out.append(judge_latency(k, v))
    for k in names_c:
        inc = increments(samples, k)[warmup:] if len(samples) > warmup + 1 else increments(samples, k)
        out.append(judge_rate(k + " per window", inc))
    return out


def _fmt(x: float) -> str:
    if not math.isfinite(x):
        return "-"
    return f"{x:.3g}" if abs(x) < 1000 else f"{x:.0f}"


def markdown(samples: list[Sample], vs: list[Verdict], header: list[str], sample_s: float,
             plot: str | None) -> str:
    lines = ["# Soak benchmark", "", *header, ""]
    lines += [f"Samples every {sample_s:g} s; the verdicts leave out the warm-up windows (see "
              "`hapticsim/soak/report.py` for the rules).", ""]
    if plot:
        lines += [f"![series over time]({plot})", ""]
    lines += ["| series | early | late | flat | rule |", "| --- | --- | --- | --- | --- |"]
    for v in vs:
        lines.append(f"| {v.name} | {_fmt(v.first)} | {_fmt(v.last)} | {'yes' if v.flat else '**no**'} | {v.note} |")
    lines += ["", f"All flat: {'yes' if all(v.flat for v in vs) else '**no**'}", "", "## Per window", ""]
    lk = sorted({k for s in samples for k in s.levels})
    ck = sorted({k for s in samples for k in s.counters})
    lines.append("| t (s) | " + " | ".join(lk) + " | " + " | ".join(f"+{k}" for k in ck) + " |")
    lines.append("| --- " * (1 + len(lk) + len(ck)) + "|")
    incs = {k: increments(samples, k) for k in ck}
    for i, s in enumerate(samples):
        cells = [_fmt(s.t_s)] + [_fmt(s.levels.get(k, math.nan)) for k in lk] + [_fmt(incs[k][i]) for k in ck]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def plot(samples: list[Sample], path: Path) -> None:
    """Memory, latency and the counters' increase per window against time, one panel each."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = [s.t_s / 60.0 for s in samples]
    fig, axes = plt.subplots(3, 1, figsize=(10, 10), sharex=True)
    for k in sorted({k for s in samples for k in s.levels if k.endswith("_rss_kib")}):
        axes[0].plot(t, [s.levels.get(k, math.nan) / 1024.0 for s in samples], marker=".", label=k[:-8])
    axes[0].set_ylabel("RSS (MiB)")
    for k in sorted({k for s in samples for k in s.levels if k.startswith("latency_")}):
        axes[1].plot(t, [s.levels.get(k, math.nan) for s in samples], marker=".", label=k)
    axes[1].set_ylabel("latency (ms)")
    for k in sorted({k for s in samples for k in s.counters}):
        inc = increments(samples, k)
        if any(x > 0 for x in inc if math.isfinite(x)):
            axes[2].plot(t, inc, marker=".", label=k)
    axes[2].set_yscale("symlog", linthresh=10)
    axes[2].set_ylabel("increase per window")
    axes[2].set_xlabel("time (min)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="upper left", ncol=3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
