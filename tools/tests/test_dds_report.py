"""The report tool on synthetic recordings: a cut (topology change) is plotted before/after and counted,
and the host's --force-log is plotted with the force steps at events, told apart between the board
force and the full-mesh reference."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from hapticsim.dds import incision, report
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


def _slit_grid(n: int = 21, pitch: float = 0.005) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[int]]:
    """A square sheet (n x n nodes, `pitch` apart) and the same sheet cut along row 12 from column 3 to 7: the
    cut's inner nodes (columns 4..6) are doubled and the faces above the row take the copies. Returns the
    homes, the triangles before and after, and the doubled nodes."""
    pts, tri = _grid(n)
    pts = pts * (pitch * (n - 1) / 0.01)
    row, doubled = 12, [12 * n + i for i in (4, 5, 6)]
    copy = {node: n * n + k for k, node in enumerate(doubled)}
    after = tri.copy()
    for f in range(len(tri)):
        cell_row, cell_col = divmod(f // 2, n - 1)
        if cell_row == row and 3 <= cell_col <= 6:
            after[f] = [copy.get(int(v), int(v)) for v in tri[f]]
    home = np.concatenate([pts, pts[doubled]])
    return home, tri, after, doubled


def _write_cut_recording(path: Path, homes: bool = True, give: float = 0.5) -> dict[str, float]:
    """A press, a cutting stroke along the slit of _slit_grid and a lift; at the end the lips stand 0.5 mm
    apart (the copies moved by +0.5 mm in y). The rendered force is (1 - give) of the normal force while
    cutting."""
    home, before, after, doubled = _slit_grid()
    n0 = len(home) - len(doubled)
    y_cut = float(home[doubled[0], 1])
    x0, x1 = float(home[doubled[0] - 1, 0]), float(home[doubled[-1] + 1, 0])
    lines = []

    def rec(topic: str, t: float, sample: dict) -> None:
        lines.append(json.dumps({"topic": topic, "wall_s": t, "sample": sample}))

    topo0 = {"object_id": 0, "name": "sheet", "revision": 0, "node_count": n0, "triangles": before.ravel().tolist()}
    topo1 = {"object_id": 0, "name": "sheet", "revision": 1, "node_count": len(home),
             "triangles": after.ravel().tolist()}
    if homes:
        topo0["home_xyz"] = home[:n0].ravel().tolist()
        topo1["home_xyz"] = home.ravel().tolist()
    rec("hapticsim_mesh_topology", 0.0, topo0)
    t_start, t_stop, cut_done = 0.3, 1.3, False
    for k in range(181):
        t = 0.01 * k
        depth = 0.004 * min(1.0, t / 0.4) if t < 1.5 else max(0.0, 0.004 * (1.0 - (t - 1.5) / 0.2))
        x = x0 + (x1 - x0) * min(1.0, max(0.0, (t - 0.4) / 0.8))
        contact = depth > 0
        normal = 150.0 * depth
        cutting = t_start <= t <= t_stop
        bar = normal * (1.0 - give) if cutting else normal
        ts = int(round(t * 1e9))
        rec("hapticsim_tool_state", t, {"tool_id": 0, "sim_time_ns": ts, "point": {"x": x, "y": y_cut, "z": -depth},
                                        "axis": {"x": 0, "y": 0, "z": 1}, "jaw": 0.0, "in_contact": contact,
                                        "contact_face": 5 if contact else -1})
        rec("hapticsim_force", t, {"tool_id": 0, "sim_time_ns": ts, "force": {"x": 0.0, "y": 0.0, "z": bar},
                                   "normal": normal, "bar": bar})
        if abs(t - t_start) < 1e-9:
            rec("hapticsim_cut_event", t, {"tool_id": 0, "sim_time_ns": ts, "kind": "CUT_START", "object_id": 0,
                                           "face": 5, "point": {"x": x, "y": y_cut, "z": -depth}})
        if abs(t - 1.0) < 1e-9:
            rec("hapticsim_mesh_topology", t, topo1)
            cut_done = True
        if abs(t - t_stop) < 1e-9:
            rec("hapticsim_cut_event", t, {"tool_id": 0, "sim_time_ns": ts, "kind": "CUT_STOP", "object_id": 0,
                                           "face": 5, "point": {"x": x, "y": y_cut, "z": -depth}})
        pts = (home if cut_done else home[:n0]).copy()
        if cut_done and t > 1.6:
            pts[n0:, 1] += 0.0005  # the lips gape after release
        rec("hapticsim_mesh_positions", t, {"object_id": 0, "revision": int(cut_done), "sim_time_ns": ts,
                                            "xyz": pts.ravel().tolist()})
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return {"x0": x0, "x1": x1, "y": y_cut, "side": float(home[:, 0].max() - home[:, 0].min())}


def test_the_cuts_open_edges_and_lips_are_found() -> None:
    home, before, after, doubled = _slit_grid()
    n = 21
    opened = {tuple(e) for e in incision.cut_open_edges(before, after).tolist()}
    lower = [12 * n + i for i in range(3, 8)]
    upper = [lower[0], *range(n * n, n * n + 3), lower[-1]]
    want = {tuple(sorted(p)) for side in (lower, upper) for p in zip(side, side[1:])}
    assert opened == want  # both lips of the slit; the sheet's own rim is not the cut's
    pairs = {tuple(p) for p in incision.lip_pairs(home, incision.cut_open_edges(before, after)).tolist()}
    assert pairs == {(d, n * n + k) for k, d in enumerate(doubled)}


@pytest.mark.parametrize("homes", [True, False])
def test_the_incision_is_zoomed_on_the_cut_and_gapes(tmp_path: Path, homes: bool) -> None:
    rec = tmp_path / "run.jsonl"
    cut = _write_cut_recording(rec, homes=homes)
    figures = report.summarise(rec, tmp_path / "out", cut_threshold=0.33)
    for png in ("incision.png", "cut_force.png"):
        assert (tmp_path / "out" / png).stat().st_size > 20_000, png
    assert figures["object0_cut_new_nodes"] == 3 and figures["object0_cut_open_edges"] == 8
    assert figures["object0_cut_lip_pairs"] == 3
    assert figures["object0_cut_lip_gap_max_m"] == pytest.approx(0.0005, rel=1e-3)
    u0, u1 = figures["object0_zoom_u0_m"], figures["object0_zoom_u1_m"]
    v0, v1 = figures["object0_zoom_v0_m"], figures["object0_zoom_v1_m"]
    # The box holds the cut and the tool's cutting path, with a margin, and is far smaller than the sheet.
    assert u0 < cut["x0"] and u1 > cut["x1"] and v0 < cut["y"] < v1
    assert u1 - u0 < 0.5 * cut["side"] and v1 - v0 < 0.3 * cut["side"]
    assert "incision.png" in (tmp_path / "out" / "summary.md").read_text(encoding="utf-8")


def test_the_cut_force_shows_the_give_while_cutting(tmp_path: Path) -> None:
    rec = tmp_path / "run.jsonl"
    _write_cut_recording(rec, give=0.4)
    figures = report.summarise(rec, tmp_path / "out", cut_threshold=0.33)
    assert figures["cut_intervals"] == 1
    assert figures["cut_rendered_share"] == pytest.approx(0.6, rel=1e-3)


def test_the_device_log_gives_the_force_along_the_stroke(tmp_path: Path) -> None:
    rec, dev = tmp_path / "run.jsonl", tmp_path / "emulator.csv"
    _write_cut_recording(rec)
    header = ("t,tick,state,target_x,target_y,target_z,pos_x,pos_y,pos_z,meas_x,meas_y,meas_z,"
              "force_x,force_y,force_z,normal_force,in_contact,face,patch_id,faults")
    rows = [header] + [f"{0.001 * i:.3f},{i},3,0,0,0,{0.015 + 1e-5 * i:.6f},0.06,-0.004,0,0,0,0,0,0.2,0.4,1,5,1,0"
                       for i in range(1, 200)]
    dev.write_text("\n".join(rows) + "\n", encoding="utf-8")
    report.summarise(rec, tmp_path / "out", device_log=dev, cut_threshold=0.33)
    assert (tmp_path / "out" / "cut_force.png").stat().st_size > 20_000
    dev.write_text(header + "\n" + rows[1].replace(",0.4,1,", ",x,1,") + "\n", encoding="utf-8")
    with pytest.raises(RecordingError, match=r"emulator.csv:2: column normal_force = 'x'"):
        report.summarise(rec, tmp_path / "out2", device_log=dev)
