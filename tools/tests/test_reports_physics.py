"""The physics report tools: they read the C++ driver's CSV/JSON (small synthetic inputs here, the
driver itself is exercised by the C++ tests), mark the Pareto front, check the 1 % target, classify
the stability map, and fail with a message naming the file, row and column on bad input."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from hapticsim.reports import __main__ as cli
from hapticsim.reports import error_runtime, extreme_cases, stability_map
from hapticsim.reports.common import ReportInputError

ERR_HEADER = (
    "scene,nodes,springs,mode,integrator,substeps,dt_s,min_displacement_m,min_force_N,level_cap,steps,ms_per_step,"
    "total_ms,time_to_1pct_ms,steps_to_1pct,rms_err_m,rms_err_pct,max_err_m,max_err_pct,force_err_N,force_err_pct,"
    "rms_nodes,peak_active,node_iterations,complete,guard_events,reference_ms"
)


def err_row(mode: str, integ: str, total_ms: float, rms_pct: float, t1: str = "", scene: str = "grid_100") -> str:
    return (f"{scene},100,300,{mode},{integ},1,0.001,1e-06,-1,none,10,{total_ms / 10},{total_ms},{t1},3,"
            f"{rms_pct * 1e-5},{rms_pct},{2 * rms_pct * 1e-5},{2 * rms_pct},1e-4,0.1,50,60,600,1,0,5")


def write_error_csv(folder: Path, rows: list[str]) -> None:
    (folder / "error_vs_runtime.csv").write_text(ERR_HEADER + "\n" + "\n".join(rows) + "\n")


def test_pareto_front_and_target(tmp_path: Path) -> None:
    write_error_csv(tmp_path, [
        err_row("full", "symplectic_euler", 100.0, 0.5, t1="50"),
        err_row("active", "symplectic_euler", 2.0, 0.8, t1="1.5"),   # fast and good: on the front
        err_row("active", "implicit_euler", 20.0, 0.01, t1="3"),     # slower, more accurate: on the front
        err_row("active", "eq3", 30.0, 0.9, t1="4"),                 # dominated by the implicit point
        err_row("active", "velocity_verlet", 1.0, 5.0),              # fastest but never reached 1 %
    ])
    pts = error_runtime.load(tmp_path / "error_vs_runtime.csv")
    error_runtime.mark_pareto(pts)
    front = {p.integrator for p in pts if p.pareto}
    assert front == {"symplectic_euler", "implicit_euler", "velocity_verlet"}
    assert not [p for p in pts if p.integrator == "eq3"][0].pareto
    t = error_runtime.target(pts)
    assert t is not None
    assert t.best_ms == pytest.approx(1.5)
    assert t.full_ms == pytest.approx(50.0)
    assert t.met
    md = error_runtime.write(tmp_path, tmp_path / "out")
    text = md.read_text()
    assert "| grid_100 |" in text and "yes" in text
    assert (tmp_path / "out" / "error_vs_runtime_grid_100.png").stat().st_size > 1000


def test_target_not_met_is_reported(tmp_path: Path) -> None:
    write_error_csv(tmp_path, [err_row("full", "implicit_euler", 10.0, 0.5, t1="4"),
                               err_row("active", "symplectic_euler", 5.0, 0.9, t1="2")])
    t = error_runtime.target(error_runtime.load(tmp_path / "error_vs_runtime.csv"))
    assert t is not None and not t.met and t.ratio == pytest.approx(0.5)
    assert "| NO |" in error_runtime.write(tmp_path, tmp_path).read_text()


def test_bad_error_csv_names_file_row_and_column(tmp_path: Path) -> None:
    write_error_csv(tmp_path, [err_row("full", "eq3", 1.0, 1.0).replace(",10,0.1,", ",ten,0.1,", 1)])
    with pytest.raises(ReportInputError, match=r"error_vs_runtime.csv: row 2, column 'steps' = 'ten': expected a number"):
        error_runtime.load(tmp_path / "error_vs_runtime.csv")
    (tmp_path / "error_vs_runtime.csv").write_text("scene,nodes\nx,1\n")
    with pytest.raises(ReportInputError, match="missing column"):
        error_runtime.load(tmp_path / "error_vs_runtime.csv")
    with pytest.raises(ReportInputError, match="file not found"):
        error_runtime.load(tmp_path / "nope.csv")


def write_stability_csv(folder: Path, bad_class: bool = False) -> None:
    lines = ["integrator,k_over_m,dt_s,zeta,omega_dt,class,energy_ratio,steps,theory_bound_s,theory_amplification"]
    for km in (1e2, 1e4, 1e6):
        w = km ** 0.5
        bound = 2.0 / w
        for dt in (1e-4, 1e-3, 1e-2):
            cls = "stable" if dt < bound else "diverged"
            if bad_class and km == 1e4 and dt == 1e-3:
                cls = "wobbly"
            for z in (0.0, 1.0):
                lines.append(f"symplectic_euler,{km},{dt},{z},{w * dt},{cls},1.0,200,{bound},1.0")
    (folder / "stability_map.csv").write_text("\n".join(lines) + "\n")


def test_stability_map_agrees_with_theory_and_plots(tmp_path: Path) -> None:
    write_stability_csv(tmp_path)
    md = stability_map.write(tmp_path, tmp_path).read_text()
    # Every cell below the bound is not diverged, every cell above is not stable.
    assert "| symplectic_euler |" in md
    row = [line for line in md.splitlines() if line.startswith("| symplectic_euler |")][0]
    cells = [c.strip() for c in row.strip("|").split("|")]
    below_ok, below_n = cells[4].split("/")
    above_ok, above_n = cells[5].split("/")
    assert below_ok == below_n and above_ok == above_n and int(above_n) > 0
    assert (tmp_path / "stability_map_symplectic_euler.png").stat().st_size > 1000


def test_stability_map_rejects_unknown_class(tmp_path: Path) -> None:
    write_stability_csv(tmp_path, bad_class=True)
    with pytest.raises(ReportInputError, match=r"column 'class' = 'wobbly': expected one of stable, bounded, diverged"):
        stability_map.load(tmp_path / "stability_map.csv")


def test_extreme_cases_table_and_errors(tmp_path: Path) -> None:
    case = {"name": "ks=1e7", "detail": "grid", "integrator": "implicit_euler x1", "steps_without_input": 10,
            "finite": True, "energy_start_J": 1.0, "energy_max_J": 1.0, "energy_end_J": 0.1,
            "max_displacement_m": 1e-3, "held_force_N": None, "guard_events": 0, "ok": True, "policy": "x: unstable"}
    (tmp_path / "extreme_cases.json").write_text(json.dumps({"cases": [case, dict(case, name="bad", ok=False)]}))
    md = extreme_cases.write(tmp_path, tmp_path).read_text()
    assert "| ks=1e7 |" in md and "FAIL" in md and "| - |" in md  # null held force shown as a dash
    (tmp_path / "extreme_cases.json").write_text(json.dumps({"cases": [{"name": "x"}]}))
    with pytest.raises(ReportInputError, match=r"cases\[0\]: missing key"):
        extreme_cases.load(tmp_path / "extreme_cases.json")
    (tmp_path / "extreme_cases.json").write_text("{not json")
    with pytest.raises(ReportInputError, match="line 1: not valid JSON"):
        extreme_cases.load(tmp_path / "extreme_cases.json")


def test_cli_reports_missing_input_cleanly(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["--data", str(tmp_path), "--only", "extreme"]) == 2
    assert "file not found" in capsys.readouterr().err
    write_stability_csv(tmp_path)
    assert cli.main(["--data", str(tmp_path), "--out", str(tmp_path / "o"), "--only", "stability"]) == 0
    assert (tmp_path / "o" / "stability_map.md").is_file()
