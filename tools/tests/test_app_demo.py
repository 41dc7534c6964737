"""The main demo (python -m hapticsim.demo, run by tools/run-demo): a short run ends with the summary,
and Ctrl-C stops every part cleanly. Skipped when the host or the bus server is not built."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hapticsim.demo.orchestrator import find_host_binary
from hapticsim.vbus.server_process import find_server_binary

pytestmark = [
    pytest.mark.skipif(find_host_binary() is None, reason="hapticsim host not built"),
    pytest.mark.skipif(find_server_binary() is None, reason="hapticsim-vbus not built"),
    pytest.mark.timeout(120),
]


def test_short_demo_prints_the_summary(tmp_path: Path) -> None:
    r = subprocess.run([sys.executable, "-m", "hapticsim.demo", "--seconds", "2", "--out", str(tmp_path),
                        "--no-record", "--quiet"], capture_output=True, text=True, timeout=110)
    assert r.returncode == 0, r.stdout + r.stderr
    for want in ("== summary ==", "rates: board loop", "latency tool sample -> ring update: p50",
                 "bus load:", "force error |F_board - F_ref|", "F_ref: the whole mesh", "cuts:",
                 "plots: none", "emulator done", "force against the truth (whole mesh converged"):
        assert want in r.stdout, r.stdout
    assert (tmp_path / "summary.json").is_file()
    # The figure against the truth is computed (samples before the first cut), not just announced.
    line = next(ln for ln in r.stdout.splitlines() if ln.startswith("force against the truth"))
    assert " % of the peak " in line and "samples" in line, line


def test_demo_with_its_recording_writes_the_plots(tmp_path: Path) -> None:
    """The main command as the README runs it: DDS recording on (loopback), the report from the recording and
    the host's force log, and its plots."""
    r = subprocess.run([sys.executable, "-m", "hapticsim.demo", "--seconds", "3", "--out", str(tmp_path), "--quiet"],
                       capture_output=True, text=True, timeout=110)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "report failed" not in r.stdout, r.stdout
    line = next(ln for ln in r.stdout.splitlines() if ln.startswith("plots: "))
    assert line != "plots: none", r.stdout
    for png in ("force_vs_reference.png", "force_deformation.png"):
        assert png in line, line
        assert next(tmp_path.rglob(png)).stat().st_size > 1000
    # The default scenario cuts: the incision zoomed on the cut and the force across the stroke.
    for png in ("incision.png", "cut_force.png"):
        assert png in line, line
        assert (tmp_path / "report" / png).stat().st_size > 20_000, png
    text = (tmp_path / "report" / "summary.md").read_text(encoding="utf-8")
    figures = dict(row.strip("| ").split(" | ") for row in text.splitlines() if row.startswith("| object0_cut"))
    assert float(figures["object0_cut_open_edges"]) > 0 and float(figures["object0_cut_lip_pairs"]) > 0, text


def test_ctrl_c_stops_every_part(tmp_path: Path) -> None:
    p = subprocess.Popen([sys.executable, "-m", "hapticsim.demo", "--seconds", "30", "--out", str(tmp_path),
                          "--no-record"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    assert p.stdout is not None
    lines: list[str] = []
    deadline = time.monotonic() + 60
    for line in p.stdout:
        lines.append(line)
        if "progress:" in line or time.monotonic() > deadline:
            break
    p.send_signal(signal.SIGINT)
    out, _ = p.communicate(timeout=60)
    text = "".join(lines) + out
    assert p.returncode == 0, text
    assert "interrupted: stopping every part" in text
    assert "== summary ==" in text and "rates: board loop" in text
    # Every child exited: the host wrote its summary, the emulator its done line, the bus its port is free.
    assert (tmp_path / "summary.json").is_file()
    port = int(text.split("virtual bus on 127.0.0.1:")[1].split(",")[0])
    import socket
    with socket.socket() as s:
        assert s.connect_ex(("127.0.0.1", port)) != 0


def test_short_demo_against_the_native_board(tmp_path: Path) -> None:
    """--device native: the firmware built for the host is the board; the scripted hand's trajectory reaches it
    over its sensor link, so the press makes contact and the cutting strokes cut (the default scene cuts)."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
    from hil_tests.devices import find_native_board
    if find_native_board() is None:
        pytest.skip("hapticsim-board-native not built")
    r = subprocess.run([sys.executable, "-m", "hapticsim.demo", "--device", "native", "--seconds", "4", "--out",
                        str(tmp_path), "--no-record", "--quiet", "--no-dds"], capture_output=True, text=True,
                       timeout=110)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "== summary ==" in r.stdout and "loop 10000 Hz" in r.stdout, r.stdout
    stats = next(ln for ln in r.stdout.splitlines() if ln.startswith("native board: NATIVE_STATS final"))
    f = dict(kv.split("=", 1) for kv in stats.split()[4:])
    assert int(f["pose_samples"]) > 100 and float(f["max_force_n"]) > 0.0 and f["faults"] == "0x0"
    cuts = next(ln for ln in r.stdout.splitlines() if ln.startswith("cuts:"))
    assert not cuts.startswith("cuts: 0 cut events"), cuts
