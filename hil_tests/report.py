"""The bench log: a Markdown report with the measured figures and PNG plots, and a JUnit XML of the HIL tests.

Tests record figures (`figure`) and traces (`plot`) through the `bench_report` fixture; the conftest collects
each test's outcome; `write` runs once at the end of the session. Plots use matplotlib's Agg backend (no
display on CI machines).
"""
from __future__ import annotations

import html
import platform
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path


@dataclass
class Figure:
    test: str
    name: str
    value: float | str
    unit: str
    note: str = ""


@dataclass
class Plot:
    test: str
    name: str
    title: str
    xlabel: str
    ylabel: str
    series: list[tuple[str, list[float], list[float]]]
    hlines: list[tuple[str, float]] = field(default_factory=list)


@dataclass
class Outcome:
    nodeid: str
    outcome: str          # passed | failed | skipped | error
    duration: float
    message: str = ""


class BenchReport:
    def __init__(self, out_dir: Path, device: str) -> None:
        self.out_dir = out_dir
        self.device = device
        self.figures: list[Figure] = []
        self.plots: list[Plot] = []
        self.outcomes: dict[str, Outcome] = {}
        self.started = time.time()

    # ---- recording ----------------------------------------------------------------------------------
    def figure(self, test: str, name: str, value: float | str, unit: str = "", note: str = "") -> None:
        self.figures.append(Figure(test, name, value, unit, note))

    def plot(self, test: str, name: str, title: str, xlabel: str, ylabel: str,
             series: list[tuple[str, list[float], list[float]]], hlines: list[tuple[str, float]] | None = None) -> None:
        self.plots.append(Plot(test, name, title, xlabel, ylabel, series, hlines or []))

    def outcome(self, nodeid: str, outcome: str, duration: float, message: str = "") -> None:
        prev = self.outcomes.get(nodeid)
        # setup/call/teardown each report: keep the worst.
        rank = {"passed": 0, "xpassed": 0, "skipped": 1, "xfailed": 1, "failed": 2, "error": 3}
        if prev is None or rank[outcome] > rank[prev.outcome]:
            self.outcomes[nodeid] = Outcome(nodeid, outcome, duration + (prev.duration if prev else 0.0), message)
        else:
            prev.duration += duration

    # ---- output -------------------------------------------------------------------------------------
    def write(self) -> Path:
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self._junit(self.out_dir / "junit.xml")
        pngs = self._plots()
        md = self.out_dir / "report.md"
        md.write_text(self._markdown(pngs), encoding="utf-8")
        return md

    def _junit(self, path: Path) -> None:
        counts = {k: sum(1 for o in self.outcomes.values() if o.outcome == k)
                  for k in ("passed", "failed", "skipped", "error", "xfailed")}
        suite = ET.Element("testsuite", name=f"hil[{self.device}]", tests=str(len(self.outcomes)),
                           failures=str(counts["failed"]), errors=str(counts["error"]),
                           skipped=str(counts["skipped"] + counts["xfailed"]),
                           time=f"{sum(o.duration for o in self.outcomes.values()):.3f}",
                           timestamp=time.strftime("%Y-%m-%dT%H:%M:%S", time.gmtime(self.started)),
                           hostname="localhost")
        for o in self.outcomes.values():
            mod, _, name = o.nodeid.partition("::")
            case = ET.SubElement(suite, "testcase", classname=mod.replace("/", ".").removesuffix(".py"),
                                 name=name, time=f"{o.duration:.3f}")
            if o.outcome == "failed":
                ET.SubElement(case, "failure", message=o.message.splitlines()[0][:200] if o.message else "")\
                    .text = o.message
            elif o.outcome == "error":
                ET.SubElement(case, "error", message=o.message.splitlines()[0][:200] if o.message else "")\
                    .text = o.message
            elif o.outcome in ("skipped", "xfailed"):
                ET.SubElement(case, "skipped", message=o.message)
        root = ET.Element("testsuites")
        root.append(suite)
        ET.ElementTree(root).write(path, encoding="utf-8", xml_declaration=True)

    def _plots(self) -> list[tuple[Plot, str]]:
        if not self.plots:
            return []
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        out = []
        for p in self.plots:
            fig, ax = plt.subplots(figsize=(7.0, 3.2), dpi=100)
            for label, xs, ys in p.series:
                ax.plot(xs, ys, label=label, linewidth=1.0)
            for label, y in p.hlines:
                ax.axhline(y, linestyle="--", linewidth=0.8, color="grey")
                ax.annotate(label, (0.01, y), xycoords=("axes fraction", "data"), fontsize=7, color="grey")
            ax.set_title(p.title, fontsize=9)
            ax.set_xlabel(p.xlabel)
            ax.set_ylabel(p.ylabel)
            ax.grid(True, linewidth=0.3)
            if len(p.series) > 1:
                ax.legend(fontsize=7)
            fig.tight_layout()
            name = f"{p.name}.png"
            fig.savefig(self.out_dir / name)
            plt.close(fig)
            out.append((p, name))
        return out

    def _markdown(self, pngs: list[tuple[Plot, str]]) -> str:
        n = len(self.outcomes)
        by = {k: sum(1 for o in self.outcomes.values() if o.outcome == k)
              for k in ("passed", "failed", "skipped", "error", "xfailed")}
        lines = [f"# Hardware-in-the-loop bench log: device `{self.device}`", "",
                 f"- date (UTC): {time.strftime('%Y-%m-%d %H:%M:%S', time.gmtime(self.started))}",
                 f"- machine: {platform.machine()} {platform.system()} {platform.release()}, Python {platform.python_version()}",
                 f"- tests: {n} ({by['passed']} passed, {by['failed']} failed, {by['skipped']} skipped, "
                 f"{by['error']} errors, {by['xfailed']} expected failures); JUnit: `junit.xml`",
                 "- device-time figures come from the tick fields of the board's messages; wall-clock figures "
                 "(latency) from the host's monotonic clock on a shared machine.", "",
                 "## Results", "", "| test | outcome | s | note |", "|---|---|---|---|"]
        for o in self.outcomes.values():
            note = html.escape(o.message.splitlines()[0][:120]).replace("|", "\\|") \
                if o.message and o.outcome != "passed" else ""
            lines.append(f"| `{o.nodeid.split('::', 1)[-1]}` | {o.outcome} | {o.duration:.1f} | {note} |")
        lines += ["", "## Measured figures", "", "| test | figure | value | unit | note |", "|---|---|---|---|---|"]
        for f in self.figures:
            v = f"{f.value:.4g}" if isinstance(f.value, float) else str(f.value)
            cells = [f"`{f.test}`", f.name, v, f.unit, f.note]
            lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
        if pngs:
            lines += ["", "## Plots", ""]
            for p, name in pngs:
                lines += [f"### {p.title}", "", f"![{p.title}]({name})", ""]
        return "\n".join(lines) + "\n"

