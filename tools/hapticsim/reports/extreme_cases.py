"""Extreme cases: a Markdown table of what each extreme scene did: no NaN or Inf,
bounded energy without input, the integrator the load-time policy chose."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from .common import ReportInputError, fmt, markdown_table

REQUIRED = ("name", "detail", "integrator", "steps_without_input", "finite", "energy_start_J", "energy_max_J",
            "energy_end_J", "max_displacement_m", "held_force_N", "guard_events", "ok")


def load(path: Path) -> list[dict[str, Any]]:
    if not path.is_file():
        raise ReportInputError(f"{path}: file not found (run hapticsim-physics-report first)")
    try:
        doc = json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise ReportInputError(f"{path}: line {e.lineno}: not valid JSON: {e.msg}") from None
    cases = doc.get("cases") if isinstance(doc, dict) else None
    if not isinstance(cases, list):
        raise ReportInputError(f"{path}: key 'cases': expected a list of cases")
    for i, c in enumerate(cases):
        missing = [k for k in REQUIRED if k not in c]
        if missing:
            raise ReportInputError(f"{path}: cases[{i}]: missing key(s) {', '.join(missing)}")
    return cases


def _num(v: Any) -> float:
    return float("nan") if v is None else float(v)


def write(data: Path, out: Path) -> Path:
    cases = load(data / "extreme_cases.json")
    out.mkdir(parents=True, exist_ok=True)
    rows = [(c["name"], c["detail"], c["integrator"], c["steps_without_input"], "yes" if c["finite"] else "NO",
             fmt(_num(c["energy_start_J"])), fmt(_num(c["energy_max_J"])), fmt(_num(c["energy_end_J"])),
             fmt(_num(c["max_displacement_m"])), fmt(_num(c["held_force_N"])), c["guard_events"],
             "ok" if c["ok"] else "FAIL") for c in cases]
    md = ["# Extreme cases\n\n",
          "Each scene is loaded through the stability policy (substep up to 64, else implicit Euler), driven, "
          "then left without input. *ok* means: every position and velocity finite, the held force finite, and "
          "the energy without input never above 1.05 times its value when the input stopped.\n\n",
          markdown_table(["case", "scene", "integrator x substeps", "steps w/o input", "finite", "E start J",
                          "E max J", "E end J", "max disp m", "held F N", "guard events", "result"], rows),
          "\n## Load-time policy messages\n\n"]
    for c in cases:
        md.append(f"- **{c['name']}**: `{str(c.get('policy', '')).splitlines()[0] if c.get('policy') else ''}`\n")
    path = out / "extreme_cases.md"
    path.write_text("".join(md))
    return path
