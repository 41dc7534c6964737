"""The contact rows of the error-vs-run-time report: host/contact's bench CSV (small synthetic input here;
the bench itself is C++) is read with clear errors, the safe iteration budget is found, and the rows,
tables and plot join the deformation report on one page."""

from __future__ import annotations

from pathlib import Path

import pytest

from hapticsim.reports import contact_error, error_runtime
from hapticsim.reports.common import ReportInputError

from test_reports_physics import err_row, write_error_csv

HEADER = ("study,technique,variant,scalar,free_nodes,iterations,run_time_s,force_N,reference_N,error_N,error_pct,"
          "baseline_s")


def tech_row(tech: str, variant: str, iters: int, err_pct: float, scalar: str = "float") -> str:
    ref = 0.1
    f = ref * (1 + err_pct / 100)
    return (f"contact_technique,{tech},{variant},{scalar},32,{iters},{iters * 2e-6},{f},{ref},{abs(f - ref)},"
            f"{err_pct},")


def write_contact_csv(folder: Path, extra: list[str] | None = None) -> None:
    rows = [
        tech_row("push_face", "one_pass", 1, 30.0), tech_row("push_face", "one_pass", 2, 0.5),
        tech_row("push_face", "one_pass", 4, 2.0),  # not monotone: 2 iterations is not a safe budget
        tech_row("push_face", "one_pass", 8, 0.1), tech_row("push_face", "one_pass", 16, 0.01),
        tech_row("sticky_node", "full_loop", 1, 600.0), tech_row("sticky_node", "full_loop", 2, 0.001),
        "iteration_cost,push_face,one_pass,float,7,1,3e-06,,,,,2.5e-07",
        "iteration_cost,push_face,one_pass,float,64,1,1.2e-04,,,,,2.4e-06",
        "whole_mesh,push_face,reference,double,14,3,0.01,0.2231,0.2231,0,0,0.01",
        "whole_mesh,push_face,rigid_ring,double,14,1,5e-05,0.2366,0.2231,0.0135,6.05,0.01",
        "whole_mesh,push_face,method300,double,14,16,2e-03,0.2300,0.2231,0.0069,3.1,0.01",
        "whole_mesh,push_face,method300,double,14,256,3e-02,0.22309,0.2231,1e-05,0.004,0.01",
    ] + (extra or [])
    (folder / contact_error.CSV_NAME).write_text(HEADER + "\n" + "\n".join(rows) + "\n")


def test_safe_iteration_budget(tmp_path: Path) -> None:
    write_contact_csv(tmp_path)
    rows = contact_error.load(tmp_path / contact_error.CSV_NAME)
    best = contact_error.iterations_to(rows, 1.0)
    assert best[("push_face", "one_pass", "float")].iterations == 8
    assert best[("sticky_node", "full_loop", "float")].iterations == 2


def test_contact_rows_join_the_error_vs_runtime_report(tmp_path: Path) -> None:
    write_error_csv(tmp_path, [err_row("full", "symplectic_euler", 100.0, 0.5, t1="50"),
                               err_row("active", "symplectic_euler", 2.0, 0.8, t1="1.5")])
    write_contact_csv(tmp_path)
    text = error_runtime.write(tmp_path, tmp_path / "out").read_text()
    # One page: the deformation tables first, then the contact sections.
    assert text.index("## grid_100") < text.index("# Contact error against run time")
    assert "## Bounded method 600 iterations" in text
    assert "## Cost of one method 600 iteration per patch size" in text
    assert "| float | 64 | push_face | 120 | 2.4 | 50 |" in text
    assert "| push_face | rigid_ring | 1 |" in text
    assert (tmp_path / "out" / "contact_error_vs_runtime.png").stat().st_size > 1000


def test_report_without_contact_rows_says_how_to_make_them(tmp_path: Path) -> None:
    write_error_csv(tmp_path, [err_row("full", "eq3", 1.0, 1.0, t1="1")])
    text = error_runtime.write(tmp_path, tmp_path).read_text()
    assert "No contact rows: run `hapticsim-contact-bench" in text


def test_bad_contact_csv_names_file_row_and_column(tmp_path: Path) -> None:
    write_contact_csv(tmp_path, ["contact_technique,push_face,one_pass,float,32,many,1e-6,0.1,0.1,0,0,"])
    with pytest.raises(ReportInputError, match=r"contact_error_vs_runtime.csv: row 15, column 'iterations' = 'many'"):
        contact_error.load(tmp_path / contact_error.CSV_NAME)
    write_contact_csv(tmp_path, ["bogus,push_face,one_pass,float,32,1,1e-6,0.1,0.1,0,0,"])
    with pytest.raises(ReportInputError, match=r"row 15, column 'study' = 'bogus': expected one of"):
        contact_error.load(tmp_path / contact_error.CSV_NAME)
    (tmp_path / contact_error.CSV_NAME).write_text("study,technique\nx,y\n")
    with pytest.raises(ReportInputError, match="missing column"):
        contact_error.load(tmp_path / contact_error.CSV_NAME)
