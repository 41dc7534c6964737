"""The report tool on synthetic recordings: a cut (topology change) is plotted before/after and counted,
and the host's --force-log is plotted with the force steps at events, told apart between the board
force and the full-mesh reference."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from hapticsim.dds import report
from hapticsim.dds.record_format import RecordingError

HEADER = "t_s,tick,patch_id,face,board_fx,board_fy,board_fz,board_fn,ref_fx,ref_fy,ref_fz,ref_fn,event\n"


def _grid(n: int) -> tuple[np.ndarray, np.ndarray]:
    xs, ys = np.meshgrid(np.linspace(0, 0.01, n), np.linspace(0, 0.01, n))
    pts = np.stack([xs.ravel(), ys.ravel(), np.zeros(n * n)], axis=1)
    tri = []
    for j in range(n - 1):
        for i in range(n - 1):
            a = j * n + i
            tri += [(a, a + 1, a + n + 1), (a, a + n + 1, a + n)]
    return pts, np.asarray(tri)


def _write_recording(path: Path) -> None:
    pts, tri = _grid(4)
    # The "cut": two extra nodes and four faces more after t = 1 s.
    pts2 = np.concatenate([pts, pts[5:7] + [0.0, 0.0, -1e-4]])
    tri2 = np.concatenate([tri, [(16, 17, 5), (16, 5, 6), (17, 6, 9), (16, 9, 10)]])
    lines = []

    def rec(topic: str, wall: float, sample: dict) -> None:
        lines.append(json.dumps({"topic": topic, "wall_s": wall, "sample": sample}))

    rec("hapticsim_mesh_topology", 10.0, {"object_id": 0, "name": "g", "revision": 0, "node_count": 16,
                                          "triangles": tri.ravel().tolist()})
    for k in range(20):
        t = 0.1 * k
        p = pts if t < 1.0 else pts2
        dent = p.copy()
        dent[5, 2] -= 0.002 * min(1.0, t)
        rec("hapticsim_mesh_positions", 10.0 + t, {"object_id": 0, "revision": 0 if t < 1.0 else 1,
                                                   "sim_time_ns": int(t * 1e9), "xyz": dent.ravel().tolist()})
        rec("hapticsim_force", 10.0 + t, {"tool_id": 0, "sim_time_ns": int(t * 1e9),
                                          "force": {"x": 0.0, "y": 0.0, "z": 0.3}, "normal": 0.3, "bar": 0.3})
        if abs(t - 1.0) < 1e-9:
            rec("hapticsim_mesh_topology", 11.0, {"object_id": 0, "name": "g", "revision": 1, "node_count": 18,
                                                  "triangles": tri2.ravel().tolist()})
            rec("hapticsim_cut_event", 11.0, {"tool_id": 0, "sim_time_ns": int(t * 1e9), "kind": "CUT_START",
                                              "object_id": 0, "face": 3, "point": {"x": 0, "y": 0, "z": 0}})
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def _write_force_log(path: Path) -> None:
    rows = [HEADER]
    for i in range(40):
        # A 50 % board step at the hand-off (i = 10) that the reference does not have; at the face change
        # (i = 25) the reference steps by 20 % and the board does not.
        fb = 0.4 * (1.5 if 10 <= i < 13 else 1.0)
        fr = 0.4 * (1.2 if i >= 25 else 1.0)
        ev = "handoff" if i == 10 else ("face" if i == 25 else "")
        rows.append(f"{0.02 * i:.3f},{i},1,7,0,0,{fb:.4f},{fb:.4f},0,0,{fr:.4f},{fr:.4f},{ev}\n")
    path.write_text("".join(rows), encoding="utf-8")


def test_report_shows_the_cut_and_the_force_against_the_reference(tmp_path: Path) -> None:
    rec, log = tmp_path / "run.jsonl", tmp_path / "force.csv"
    _write_recording(rec)
    _write_force_log(log)
    figures = report.summarise(rec, tmp_path / "out", log)
    assert figures["object0_faces_first"] == 18 and figures["object0_faces_last"] == 22
    assert figures["cut_events"] == 1
    for png in ("force_deformation.png", "cut_topology.png", "force_vs_reference.png"):
        assert (tmp_path / "out" / png).stat().st_size > 10_000, png
    # The step table tells whose spike it is.
    assert figures["step_handoff_board_max"] == pytest.approx(0.5, rel=1e-3)
    assert figures["step_handoff_ref_max"] == pytest.approx(0.0, abs=1e-9)
    assert figures["step_face_board_max"] == pytest.approx(0.0, abs=1e-9)
    assert figures["step_face_ref_max"] == pytest.approx(0.2, rel=1e-3)
    text = (tmp_path / "out" / "summary.md").read_text(encoding="utf-8")
    assert "| handoff | 1 | 50.0% | 50.0% | 0.0% | 0.0% |" in text
    assert "cut_topology.png" in text


def test_a_malformed_force_log_names_file_line_and_column(tmp_path: Path) -> None:
    bad = tmp_path / "force.csv"
    bad.write_text(HEADER + "0.1,1,1,7,0,0,x,0.3,0,0,0.3,0.3,\n", encoding="utf-8")
    with pytest.raises(RecordingError, match=r"force.csv:2: column board_fz = 'x'"):
        report.read_force_log(bad)
    bad.write_text("t,f\n", encoding="utf-8")
    with pytest.raises(RecordingError, match=r"force.csv:1: header"):
        report.read_force_log(bad)


def test_the_hosts_force_log_with_the_tool_point_is_read(tmp_path: Path) -> None:
    """The header the running host writes (the tool point after the event), as the main command's report reads it."""
    log = tmp_path / "force.csv"
    log.write_text(HEADER.rstrip("\n") + ",tool_x,tool_y,tool_z\n"
                   "0.1,1,1,7,0,0,0.3,0.3,0,0,0.3,0.3,download,0.001,0.002,-0.003\n", encoding="utf-8")
    out = report.read_force_log(log)
    assert out["event"] == ["download"]
    assert out["tool_z"][0] == pytest.approx(-0.003)
    assert out["board_fz"][0] == pytest.approx(0.3)
    log.write_text(HEADER.rstrip("\n") + ",tool_x,tool_y,tool_z\n0.1,1,1,7,0,0,0.3,0.3,0,0,0.3,0.3,,0.001,0.002\n",
                   encoding="utf-8")
    with pytest.raises(RecordingError, match=r"force.csv:2: 15 fields, expected 16"):
        report.read_force_log(log)
