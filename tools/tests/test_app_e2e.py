"""End-to-end: the C++ host (host/app) against the Python device emulator over the virtual CAN bus.

Short real-time runs (about 3 s each); every process started here is stopped here. Skipped when the
host or the bus server is not built (cmake --build --preset host --target hapticsim hapticsim-vbus).
"""
from __future__ import annotations

import json
import os
import random
import re
import signal
import subprocess
import sys
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest

from hapticsim.demo.orchestrator import find_host_binary
from hapticsim.vbus.server_process import VbusServer, find_server_binary, repo_root

ROOT = repo_root()
SCENES = ROOT / "host" / "scenes"
HOST = find_host_binary()

pytestmark = [
    pytest.mark.skipif(HOST is None, reason="hapticsim host not built"),
    pytest.mark.skipif(find_server_binary() is None, reason="hapticsim-vbus not built"),
    pytest.mark.timeout(90),
]


@pytest.fixture()
def vbus() -> Iterator[VbusServer]:
    with VbusServer(channels=("can0",)) as server:
        yield server


def url(v: VbusServer) -> str:
    return f"socketcand://127.0.0.1:{v.port}/can0"


def contact_point(scene: Path) -> str:
    assert HOST is not None
    r = subprocess.run([str(HOST), "--scene", str(scene), "--suggest-contact"], capture_output=True, text=True,
                       timeout=60, check=True)
    return r.stdout.strip()


def start_host(v: VbusServer, scene: Path, seconds: float, summary: Path, *extra: str) -> subprocess.Popen[str]:
    assert HOST is not None
    return subprocess.Popen([str(HOST), "--scene", str(scene), "--bus", url(v), "--seconds", str(seconds),
                             "--handshake-timeout", "15", "--summary-json", str(summary), *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def start_emulator(v: VbusServer, scenario: str, point: str, seconds: float) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, "-m", "hapticsim.emulator", "--bus", url(v), "--scenario", scenario,
                             f"--contact-point={point}", "--duration", str(seconds), "--no-status"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def interrupt(p: subprocess.Popen[str], timeout: float = 30.0) -> tuple[int, str, str]:
    """Ctrl-C for the host: it stops cleanly and prints its summary."""
    if p.poll() is None:
        p.send_signal(signal.SIGINT)
    return finish(p, timeout)


def finish(p: subprocess.Popen[str], timeout: float = 60.0) -> tuple[int, str, str]:
    try:
        out, err = p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        p.send_signal(signal.SIGINT)
        try:
            out, err = p.communicate(timeout=5)
        except subprocess.TimeoutExpired:
            p.kill()
            out, err = p.communicate()
    return int(p.returncode), out, err


@pytest.mark.parametrize("scene_name,scenario", [
    ("default.toml", "cut"), ("grid.toml", "press-slide"), ("layered_organ.toml", "press"),
    ("tetrahedron.toml", "press"), ("organ_cm.toml", "press-slide")])
def test_host_against_emulator_on_every_example_scene(vbus: VbusServer, tmp_path: Path, scene_name: str,
                                                      scenario: str) -> None:
    scene = SCENES / scene_name
    summary = tmp_path / "summary.json"
    host = start_host(vbus, scene, 60, summary)
    emu = start_emulator(vbus, scenario, contact_point(scene), 2.5)
    erc, _, eerr = finish(emu)
    rc, out, err = interrupt(host)
    assert rc == 0, err + eerr
    s = json.loads(summary.read_text())
    assert s["handshakes"] >= 1
    assert s["tool_states"] > 100, err
    if scene_name == "tetrahedron.toml":
        # No tools, no contact: the host builds no contact search and sends no patch.
        assert "no contact search" in err
        assert s["downloads"] == 0
        return
    assert s["downloads"] >= 1, err
    assert s["patch_updates"] > 50, err
    assert s["propagation_steps"] == s["patch_updates"]
    assert s["ring_updates"] > 5
    assert s["latency_samples"] == s["ring_updates"]
    assert s["latency_p99_ms"] >= s["latency_p50_ms"] > 0
    assert s["force_samples"] > 0
    assert "latency tool sample -> ring update" in out
    assert erc == 0, eerr
    if scenario == "cut":
        # The cautery's strokes pass the default disc's threshold: the host cut the faces (the mesh grew),
        # sent the patch again on the new topology, and kept running to the end (rc 0, summary written).
        assert s["cuts_started"] >= 1, err
        assert s["cut_transitions"] >= 1, err
        assert s["faces_end"] > s["faces_start"] and s["nodes_end"] > s["nodes_start"], s
        assert s["cut_downloads"] >= 1, s
        assert "cut started on face" in err and "faces 864 -> " in out
    else:
        assert s["faces_end"] == s["faces_start"]


@pytest.mark.parametrize("home", ["surface", "where_made"])
def test_one_incision_stroke_is_one_cut_that_relaxes_to_the_surface_and_gapes(vbus: VbusServer, tmp_path: Path,
                                                                              home: str) -> None:
    """The default scene's incision: one cautery stroke through the cutting threshold, lift-off, a second's rest.
    By default the cut's new nodes rest on the undeformed surface and the lips stand apart under the pre-tension
    ([0041]); with the literal reading of [0115] (material.cut_new_node_home = "where_made") they stay in the
    dent the tool pressed."""
    scene = tmp_path / "default.toml"
    text = (SCENES / "default.toml").read_text()
    assert "cut_force_threshold = 0.33" in text
    scene.write_text(text.replace("cut_force_threshold = 0.33",
                                  f'cut_force_threshold = 0.33\ncut_new_node_home = "{home}"'))
    summary = tmp_path / "summary.json"
    host = start_host(vbus, scene, 60, summary)
    emu = start_emulator(vbus, "cut", contact_point(SCENES / "default.toml"), 3.2)
    erc, _, eerr = finish(emu)
    rc, out, err = interrupt(host)
    assert rc == 0 and erc == 0, err + eerr
    s = json.loads(summary.read_text())
    assert "incision at the end" in out, out
    assert s["cut_new_nodes"] >= 6, s
    if home == "surface":
        assert s["cuts_made"] == 1, err  # one stroke, one cut, across every re-download and hand-off
        assert s["cut_off_surface_max_m"] < 5e-4, s
        assert s["cut_gap_mean_m"] > 1e-4, s
    else:
        assert s["cut_off_surface_mean_m"] > 2e-3, s


def run_grid_press(vbus: VbusServer, tmp_path: Path, name: str, material: str) -> dict[str, float]:
    """The grid scene's press with extra material lines; the host's JSON summary."""
    scene = tmp_path / f"{name}.toml"
    text = (SCENES / "grid.toml").read_text()
    assert "friction = 0.3" in text
    scene.write_text(text.replace("friction = 0.3", "friction = 0.3\n" + material))
    summary = tmp_path / f"{name}.json"
    host = start_host(vbus, scene, 60, summary)
    emu = start_emulator(vbus, "press", contact_point(SCENES / "grid.toml"), 1.4)
    erc, _, eerr = finish(emu)
    rc, _, err = interrupt(host)
    assert rc == 0 and erc == 0, err + eerr
    s: dict[str, float] = json.loads(summary.read_text())
    assert s["force_samples"] > 20, s
    return s


def test_return_half_springs_change_the_feedback_and_not_the_deformation(vbus: VbusServer, tmp_path: Path) -> None:
    """Claims 10-12, 40-44 end to end: material.return_scale reaches the board in the patch; return half-springs of
    twice the forward constants raise the force the hand gets, while the deformation the board streams (the forward
    springs') stays the same."""
    net = run_grid_press(vbus, tmp_path, "net", "")
    ret = run_grid_press(vbus, tmp_path, "ret", "return_scale = 2.0")
    # The home spring counts in the feedback as before (claim 44), so the force grows by less than the scale.
    assert 1.15 * net["force_board_p50_n"] < ret["force_board_p50_n"] < 2.05 * net["force_board_p50_n"], (net, ret)
    d0, d1 = net["peak_patch_displacement_m"], ret["peak_patch_displacement_m"]
    assert d0 > 1e-3 and abs(d1 - d0) < 0.1 * d0, (d0, d1)


def press_curve(vbus: VbusServer, tmp_path: Path, name: str, material: str) -> float:
    """The grid press with the material lines: the board's normal force at 2.6 mm over that at 1.3 mm."""
    scene = tmp_path / f"{name}.toml"
    text = (SCENES / "grid.toml").read_text()
    for key, value in (("ks = 80.0", "ks"), ("home_ks = 20.0", "home_ks")):
        assert key in text, value
    if material:
        text = text.replace("ks = 80.0", "ks = 4.0e4").replace("home_ks = 20.0", "home_ks = 1.0e4")
    scene.write_text(text.replace("friction = 0.3", "friction = 0.3\n" + material))
    log = tmp_path / f"{name}.csv"
    point = contact_point(SCENES / "grid.toml")
    surface_z = float(point.split(",")[2])
    host = start_host(vbus, scene, 60, tmp_path / f"{name}.json", "--force-log", str(log))
    emu = start_emulator(vbus, "press", point, 1.0)
    erc, _, eerr = finish(emu)
    rc, _, err = interrupt(host)
    assert rc == 0 and erc == 0, err + eerr
    import csv
    rows = [(surface_z - float(r["tool_z"]), float(r["board_fn"])) for r in csv.DictReader(log.open())]
    def at(depth: float) -> float:
        return min(rows, key=lambda r: abs(r[0] - depth))[1]
    assert max(d for d, _ in rows) > 2.7e-3, rows[-5:]
    return at(2.6e-3) / at(1.3e-3)


def test_the_power_law_changes_the_force_curve(vbus: VbusServer, tmp_path: Path) -> None:
    """[0130]'s power law end to end (material.spring_law = "power": the host's propagation and the board's patch,
    patch_download.spring_power): doubling the press depth raises the force by more than under Hooke's law (ks and
    home_ks in N/m^2, set to give the Hooke sheet's force at a 2 mm extension)."""
    hooke = press_curve(vbus, tmp_path, "hooke", "")
    square = press_curve(vbus, tmp_path, "square", 'spring_law = "power"')
    assert hooke > 1.3, hooke
    assert square > 1.25 * hooke, (hooke, square)


def test_half_edge_springs_halve_the_edge_stiffness_the_board_gets(vbus: VbusServer, tmp_path: Path) -> None:
    """[0067]'s half-spring model (material.half_edge_springs): every directed half-edge spring at ks/2, in the host's
    mesh and so in the springs of every patch: the same press meets a softer sheet."""
    full = run_grid_press(vbus, tmp_path, "full", "")
    half = run_grid_press(vbus, tmp_path, "half", "half_edge_springs = true")
    assert half["force_board_p50_n"] < 0.9 * full["force_board_p50_n"], (full, half)


@pytest.mark.parametrize("technique", ["sticky_node", "shrink_face", "push_face"])
def test_board_force_follows_the_full_mesh_reference_for_every_technique(vbus: VbusServer, tmp_path: Path,
                                                                         technique: str) -> None:
    """The board runs the scene's technique (the host writes its register) and the force it renders agrees with
    the host's full-mesh reference at the same tick: a board left on another technique renders a force off by a
    factor (shrink face's average of three sticky nodes against one sticky node is about 3x)."""
    scene = tmp_path / "grid.toml"
    text = (SCENES / "grid.toml").read_text()
    assert 'technique = "push_face"' in text
    scene.write_text(text.replace('technique = "push_face"', f'technique = "{technique}"'))
    summary = tmp_path / "summary.json"
    host = start_host(vbus, scene, 60, summary)
    emu = start_emulator(vbus, "press-slide", contact_point(scene), 3.0)
    erc, _, eerr = finish(emu)
    rc, _, err = interrupt(host)
    assert rc == 0 and erc == 0, err + eerr
    s = json.loads(summary.read_text())
    assert s["force_samples"] >= 20, s
    ref, board = s["force_reference_p50_n"], s["force_board_p50_n"]
    assert ref > 0.01, s
    assert 0.85 <= board / ref <= 1.18, (technique, board, ref)
    assert s["force_normal_error_p50_n"] <= 0.1 * ref, (technique, s["force_normal_error_p50_n"], ref)


def test_default_scene_enables_cutting_and_the_grid_friction(vbus: VbusServer, tmp_path: Path) -> None:
    # Only what the scene needs is built; the log says what is enabled. No viewer configured: no DDS.
    for name, want, absent in (("default.toml", "cutting", "no friction"), ("grid.toml", "friction", "no cutting")):
        host = start_host(vbus, SCENES / name, 0.3, tmp_path / "s.json", "--handshake-timeout", "0.2")
        _, _, err = finish(host)
        line = next(ln for ln in err.splitlines() if "enabled:" in ln)
        assert want in line and absent in line and "no DDS" in line, line


def test_the_log_says_which_spring_mechanisms_are_on(vbus: VbusServer, tmp_path: Path) -> None:
    # A scene that uses none of them says nothing of them; one that uses each says so.
    plain = start_host(vbus, SCENES / "grid.toml", 0.3, tmp_path / "p.json", "--handshake-timeout", "0.2")
    _, _, err = finish(plain)
    line = next(ln for ln in err.splitlines() if "enabled:" in ln)
    assert "power-law" not in line and "return half-spring" not in line and "half-edge" not in line, line
    scene = tmp_path / "all.toml"
    text = (SCENES / "grid.toml").read_text().replace("ks = 80.0", "ks = 4.0e4").replace("home_ks = 20.0", "home_ks = 1.0e4")
    scene.write_text(text.replace("friction = 0.3", 'friction = 0.3\nspring_law = "power"\nspring_power = 2.5\n'
                                  "return_scale = 1.5\nhalf_edge_springs = true"))
    host = start_host(vbus, scene, 0.3, tmp_path / "s.json", "--handshake-timeout", "0.2")
    _, _, err = finish(host)
    line = next(ln for ln in err.splitlines() if "enabled:" in ln)
    assert "power-law springs (p = 2.5" in line and "return half-spring feedback (x1.5" in line, line
    assert "half-edge springs" in line, line


def test_capability_mismatch_is_refused_with_a_clear_error(vbus: VbusServer, tmp_path: Path) -> None:
    # An emulated board built without the cutting feature, in this process, on the same bus.
    import can
    import numpy as np

    from hapticsim import protocol as P
    from hapticsim.emulator.device import BUILT_IN, DeviceConfig
    from hapticsim.emulator.emulator import Emulator
    from hapticsim.emulator.scenarios import make_scenario

    bus = can.Bus(interface="hapticsim_vbus", host="127.0.0.1", port=vbus.port, channel="can0")
    try:
        cfg = DeviceConfig(features=int(BUILT_IN) & ~int(P.FeatureBits.CUTTING))
        emu = Emulator(bus, make_scenario("press", np.array([0.02, 0.02, 0.0])), cfg)
        t = threading.Thread(target=emu.run, args=(3.0, "real"), daemon=True)
        t.start()
        host = start_host(vbus, SCENES / "default.toml", 10, tmp_path / "s.json")
        rc, _, err = finish(host)
        t.join(timeout=10)
    finally:
        bus.shutdown()
    assert rc == 1
    assert "refusing to run" in err and "lacks feature(s) cutting" in err, err
    assert "default.toml" in err


def test_device_disconnect_and_reconnect(vbus: VbusServer, tmp_path: Path) -> None:
    scene = SCENES / "default.toml"
    point = contact_point(scene)
    summary = tmp_path / "summary.json"
    host = start_host(vbus, scene, 60, summary)
    first = start_emulator(vbus, "hold", point, 1.5)
    finish(first)                 # the board goes away: the host notices the silence
    import time
    time.sleep(3.0)
    second = start_emulator(vbus, "press", point, 1.5)
    erc, _, eerr = finish(second)
    rc, _, err = interrupt(host)
    assert rc == 0, err
    s = json.loads(summary.read_text())
    assert "board silent" in err
    assert s["handshakes"] >= 2, err
    assert s["downloads"] >= 2, err   # the new board got a patch again
    assert erc == 0, eerr


@pytest.mark.parametrize("bad", sorted((ROOT / "host" / "mesh" / "tests" / "bad_scenes").glob("*.toml"))[:6],
                         ids=lambda p: p.name)
def test_bad_scene_files_are_refused_naming_the_file(bad: Path) -> None:
    assert HOST is not None
    r = subprocess.run([str(HOST), "--scene", str(bad), "--bus", "socketcand://127.0.0.1:9/can0"],
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 2
    assert bad.name in r.stderr and "expected" in r.stderr, r.stderr


def test_bad_command_line() -> None:
    assert HOST is not None
    r = subprocess.run([str(HOST), "--bus", "socketcand://192.168.1.2:29536/can0"], capture_output=True, text=True,
                       timeout=30)
    assert r.returncode == 2 and "only loopback" in r.stderr


def record_press(vbus: VbusServer, tmp_path: Path) -> Path:
    """A 2 s press on the default scene with the host publishing on DDS and the recorder (Python cyclonedds
    binding, in its own process: it installs a SIGINT handler) writing every topic; returns the recording."""
    import time
    domain = random.randint(100, 199)
    scene = SCENES / "default.toml"
    rec_file = tmp_path / "run.jsonl"
    recorder = subprocess.Popen([sys.executable, "-m", "hapticsim.dds.recorder", "--out", str(rec_file),
                                 "--domain", str(domain), "--seconds", "60"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        # The recorder opens its file once its reader and its SIGINT handler are in place: wait for that
        # (importing the binding takes seconds on a loaded machine), so the Ctrl-C below cannot come first.
        deadline = time.monotonic() + 60
        while not rec_file.exists() and recorder.poll() is None and time.monotonic() < deadline:
            time.sleep(0.1)
        host = start_host(vbus, scene, 60, tmp_path / "s.json", "--dds", "--dds-domain", str(domain))
        emu = start_emulator(vbus, "press", contact_point(scene), 2.0)
        finish(emu)
        rc, _, err = interrupt(host)
    finally:
        interrupt(recorder)
    assert rc == 0, err
    return rec_file


def test_dds_topics_read_by_the_python_binding(vbus: VbusServer, tmp_path: Path) -> None:
    from hapticsim.dds.record_format import read_records

    rec_file = record_press(vbus, tmp_path)
    counts: dict[str, int] = {}
    first: dict[str, dict] = {}
    for topic, _wall, sample in read_records(rec_file):
        counts[topic] = counts.get(topic, 0) + 1
        first.setdefault(topic, sample)
    assert counts.get("hapticsim_mesh_topology", 0) >= 1, counts
    assert counts.get("hapticsim_mesh_positions", 0) > 20, counts
    assert counts.get("hapticsim_tool_state", 0) > 20, counts
    assert counts.get("hapticsim_force", 0) > 5, counts
    assert counts.get("hapticsim_device_status", 0) >= 2, counts
    topo = first["hapticsim_mesh_topology"]
    assert topo["node_count"] == 469 and len(topo["triangles"]) % 3 == 0
    assert len(first["hapticsim_mesh_positions"]["xyz"]) == 3 * 469



@pytest.mark.parametrize("device", ["emulator", "native", "qemu"])
def test_layered_organ_inner_layer_is_felt_through_the_outer_one(tmp_path: Path, device: str) -> None:
    """[0130]: the layered organ's surfaces propagate as one body and the board's patch carries the connectors
    (folded into its home springs), so a stiffer connection to the inner layer raises the force of the same
    press on every device, and the board still agrees with the host's reference (which simulates them)."""
    if device == "qemu":
        from hil_tests.devices import find_qemu_image
        if find_qemu_image() is None:
            pytest.skip("no QEMU firmware image (cmake --preset fw-qemu && cmake --build --preset fw-qemu)")
    text = (SCENES / "layered_organ.toml").read_text()
    assert "connector_ks = 20.0" in text
    board: dict[float, float] = {}
    truth_rms: dict[float, float] = {}
    for ks in (0.01, 60.0):
        scene = tmp_path / f"layered_{ks}.toml"
        scene.write_text(text.replace("connector_ks = 20.0", f"connector_ks = {ks}"))
        out = tmp_path / f"out_{ks}"
        r = subprocess.run([sys.executable, "-m", "hapticsim.demo", "--device", device, "--scene", str(scene),
                            "--seconds", "4", "--scenario", "press", "--no-record", "--quiet", "--out", str(out)],
                           capture_output=True, text=True, timeout=240)
        assert r.returncode == 0, r.stdout + r.stderr
        assert "objects propagating as 1 body" in r.stdout + r.stderr
        s = json.loads((out / "summary.json").read_text())
        assert s["force_samples"] >= 20, s
        ref, b = s["force_reference_p50_n"], s["force_board_p50_n"]
        assert ref > 0.01, s
        assert 0.85 <= b / ref <= 1.15, (device, ks, b, ref)
        board[ks] = b
        # Against the truth, which solves the whole body (both layers, the connectors) converged.
        m = re.search(r"force against the truth [^\n]*?\): rms ([0-9.]+) %, max ([0-9.]+) %", r.stdout)
        assert m, r.stdout
        truth_rms[ks] = float(m.group(1))
        assert truth_rms[ks] <= 10.0, (device, ks, m.group(0))
    print(f"{device}: board |F| p50 by connector_ks: {board}, rms % against the truth: {truth_rms}")
    assert board[60.0] > 1.3 * board[0.01], board


def test_solver_level_cap_and_thresholds_bound_the_propagation(vbus: VbusServer, tmp_path: Path) -> None:
    """[0060]-[0061]: [solver] max_level keeps every moving node within that level of the board's nodes, and a
    coarser min_displacement stops the wavefront sooner; the log says which rule runs."""
    text = (SCENES / "grid.toml").read_text()
    assert "[solver]\n" in text
    point = contact_point(SCENES / "grid.toml")
    runs: dict[str, dict[str, float]] = {}
    for name, extra in (("default", ""), ("cap", "max_level = 2\n"), ("coarse", "min_displacement = 2e-6\n")):
        scene = tmp_path / f"grid_{name}.toml"
        scene.write_text(text.replace("[solver]\n", "[solver]\n" + extra))
        summary = tmp_path / f"summary_{name}.json"
        host = start_host(vbus, scene, 60, summary)
        emu = start_emulator(vbus, "press", point, 2.0)
        erc, _, eerr = finish(emu)
        rc, _, err = interrupt(host)
        assert rc == 0 and erc == 0, err + eerr
        if name == "cap":
            assert "up to level 2" in err, err
        else:
            assert "no level cap" in err, err
        runs[name] = json.loads(summary.read_text())
        assert runs[name]["propagation_steps"] > 50, runs[name]
    print({k: (v["propagation_peak_nodes"], v["propagation_peak_level"]) for k, v in runs.items()})
    assert runs["default"]["propagation_peak_level"] > 2
    assert 1 <= runs["cap"]["propagation_peak_level"] <= 2
    assert runs["cap"]["propagation_peak_nodes"] < runs["default"]["propagation_peak_nodes"]
    assert 0 < runs["coarse"]["propagation_peak_nodes"] < runs["default"]["propagation_peak_nodes"]
