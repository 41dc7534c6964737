"""The C++ publisher's DDS topics, read with the Python binding over the loopback-only configuration."""

from __future__ import annotations

import os
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from hapticsim.dds import listen
from hapticsim.dds.topics import LOOPBACK_CONFIG

ROOT = Path(__file__).resolve().parents[2]
BUILD = Path(os.environ.get("HAPTICSIM_BUILD_DIR", ROOT / "build" / "host"))
PUBLISHER = BUILD / "host" / "dds" / "hapticsim-dds-publish"


def test_shipped_configuration_is_loopback_only() -> None:
    ns = {"c": "https://cdds.io/config"}
    root = ET.parse(LOOPBACK_CONFIG).getroot()
    general = root.find("c:Domain/c:General", ns)
    assert general is not None
    assert general.findtext("c:AllowMulticast", namespaces=ns) == "false"
    names = [e.get("name") for e in general.findall("c:Interfaces/c:NetworkInterface", ns)]
    assert names == ["lo"]
    peers = [e.get("Address") for e in root.findall("c:Domain/c:Discovery/c:Peers/c:Peer", ns)]
    assert peers == ["127.0.0.1"]


@pytest.mark.skipif(not PUBLISHER.exists(), reason=f"C++ publisher not built at {PUBLISHER} (run the host build)")
def test_python_binding_reads_every_published_topic() -> None:
    domain = 74
    proc = subprocess.Popen([str(PUBLISHER), "--domain", str(domain), "--seconds", "4", "--rate", "100"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        logs = listen.collect(domain, seconds=2.5)
    finally:
        out, err = proc.communicate(timeout=20)
    assert proc.returncode == 0, err

    topo = logs["hapticsim_mesh_topology"].samples
    assert len(topo) == 1, "topology is transient-local: a late reader gets exactly the last one"
    assert topo[0].name == "sheet" and topo[0].node_count == 16
    assert len(topo[0].triangles) == 3 * 18 and max(topo[0].triangles) == 15

    positions = logs["hapticsim_mesh_positions"].samples
    assert len(positions) >= 20
    assert all(len(p.xyz) == 16 * 3 for p in positions)
    times = [p.sim_time_ns for p in positions]
    assert times == sorted(times)

    tools = {t.sim_time_ns: t for t in logs["hapticsim_tool_state"].samples}
    forces = logs["hapticsim_force"].samples
    matched = [(tools[f.sim_time_ns], f) for f in forces if f.sim_time_ns in tools]
    assert len(matched) >= 10
    for tool, force in matched:
        # The synthetic scene renders a 200 N/m spring under the tool point.
        assert force.normal == pytest.approx(-200.0 * tool.point.z, rel=1e-5, abs=1e-7)
        assert tool.in_contact and tool.contact_face == 4

    patch = logs["hapticsim_board_patch"].samples
    assert len(patch) == 1, "the board patch is transient-local like the topology"
    assert (patch[0].patch_id, patch[0].contact_face, patch[0].revision) == (7, 4, 1)
    assert list(patch[0].faces) == [4, 5, 1, 7]
    assert list(patch[0].nodes) == [5, 6, 9, 10, 1, 2] and list(patch[0].ring_nodes) == [0, 3, 4, 8, 13, 14]

    status = logs["hapticsim_device_status"].samples
    assert status and status[-1].identity == "synthetic" and status[-1].link_up
    assert "published" in out


@pytest.mark.skipif(not PUBLISHER.exists(), reason=f"C++ publisher not built at {PUBLISHER} (run the host build)")
def test_recorder_report_and_headless_viewer(tmp_path: Path) -> None:
    from hapticsim.dds import recorder, report, viewer
    from hapticsim.dds.record_format import RecordingError

    proc = subprocess.Popen([str(PUBLISHER), "--domain", "77", "--seconds", "5", "--rate", "50"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        rec = tmp_path / "run.jsonl"
        counts = recorder.record(rec, 77, seconds=1.5, progress=False)
        frames = viewer.run(77, seconds=1.5, fps=4, out_dir=tmp_path / "view", window=False)
    finally:
        proc.communicate(timeout=20)
    assert counts["hapticsim_mesh_topology"] == 1 and counts["hapticsim_force"] > 10
    figures = report.summarise(rec, tmp_path / "report")
    assert (tmp_path / "report" / "force_deformation.png").stat().st_size > 10_000
    # The synthetic dent is at most 3 mm deep and renders at most 0.6 N.
    assert 0 < figures["peak_displacement_m"] <= 0.003 + 1e-6
    assert 0 < figures["peak_force_n"] <= 0.6 + 1e-5
    assert len(frames) >= 2 and (tmp_path / "view" / "animation.gif").exists()

    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"topic": "x", "wall_s": 0, "sample": {}}\nnot json\n', encoding="utf-8")
    with pytest.raises(RecordingError, match="bad.jsonl:2"):
        list(report.read_records(bad))
