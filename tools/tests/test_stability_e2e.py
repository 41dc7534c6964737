"""End-to-end: one stability check, obeyed by hapticsim-scene-info and the host, and the host's run-time guard.

The C++ host against the Python device emulator over the virtual CAN bus (see test_app_e2e.py), with the
hostile-board suite's watcher node on the bus decoding everything the host sends. Asserted:
- an unstable light-node scene (node mass 2e-4 kg, dt beyond the damped bound): scene-info and the host print
  the same decision line (same numbers), the host runs it substepped as the policy says, the JSON summary
  carries the same step bound and substeps, and the run stays stable (no guard event);
- the same scene under policy refuse: the host refuses it at start-up with the same line.
The run-time guard on a blow-up the load-time check cannot see (a press that stiffens the mesh) is
host/app's HostSession.ABlowUpInTheRunIsCaughtAndNoRingCarriesIt (a scripted board can press that deep).
Skipped when the host, scene-info or the bus server is not built.
"""
from __future__ import annotations

import dataclasses
import json
import math
import re
import subprocess
from pathlib import Path

import pytest

from hapticsim import protocol as P
from hapticsim.vbus.server_process import VbusServer, find_server_binary, repo_root
from test_app_e2e import HOST, contact_point, finish, interrupt, start_emulator, start_host, vbus  # noqa: F401
from test_host_hostile_board import Watcher

ROOT = repo_root()
SCENE_INFO = ROOT / "build" / "host" / "host" / "mesh" / "hapticsim-scene-info"
LIGHT = ROOT / "host" / "physics" / "tests" / "scenes" / "light_nodes.toml"
LIGHT_REFUSE = ROOT / "host" / "physics" / "tests" / "scenes" / "light_nodes_refuse.toml"

pytestmark = [
    pytest.mark.skipif(HOST is None, reason="hapticsim host not built"),
    pytest.mark.skipif(not SCENE_INFO.exists(), reason="hapticsim-scene-info not built"),
    pytest.mark.skipif(find_server_binary() is None, reason="hapticsim-vbus not built"),
    pytest.mark.timeout(120),
]

def scene_info_line(scene: Path) -> tuple[int, str]:
    """scene-info's exit status and its decision line (after "stability: ")."""
    r = subprocess.run([str(SCENE_INFO), str(scene)], capture_output=True, text=True, timeout=60)
    lines = [ln for ln in (r.stdout + r.stderr).splitlines() if ln.startswith("stability: ")]
    assert len(lines) == 1, r.stdout + r.stderr
    return r.returncode, lines[0].removeprefix("stability: ")


def host_line(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.startswith("hapticsim: stability: ")]
    assert len(lines) == 1, err
    return lines[0].removeprefix("hapticsim: stability: ")


def dt_max_of(line: str) -> float:
    m = re.search(r"explicit bound dt_max ([0-9.e+-]+) s", line)
    assert m, line
    return float(m.group(1))


def finite_numbers(obj: object) -> list[float]:
    """Every float in a decoded message (dataclasses, tuples, lists)."""
    if isinstance(obj, float):
        return [obj]
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return [x for f in dataclasses.fields(obj) for x in finite_numbers(getattr(obj, f.name))]
    if isinstance(obj, (list, tuple)):
        return [x for v in obj for x in finite_numbers(v)]
    return []


class Recording:
    """Wraps the watcher's reassembler to keep every host message it decodes."""

    def __init__(self, inner: P.Reassembler) -> None:
        self.inner = inner
        self.messages: list[object] = []

    def feed(self, can_id: int, data: bytes, timestamp: float) -> object:
        msg = self.inner.feed(can_id, data, timestamp)
        if msg is not None:
            self.messages.append(msg)
        return msg


def recording_watcher(v: VbusServer) -> tuple[Watcher, Recording]:
    w = Watcher(v, "fd")
    rec = Recording(w.reasm)
    w.reasm = rec  # type: ignore[assignment]
    return w, rec


def stray_numbers(w: Watcher, rec: Recording) -> list[str]:
    """The frames the watcher could not decode, and the host messages that carry a non-finite number."""
    return w.host_bad + [f"{type(m).__name__}: {m}" for m in rec.messages
                         if not all(math.isfinite(x) for x in finite_numbers(m))]


def test_scene_info_and_the_host_apply_the_same_bound_and_the_policy_repairs_a_light_node_scene(
        vbus: VbusServer, tmp_path: Path) -> None:
    rc, info = scene_info_line(LIGHT)
    assert rc == 0 and "policy substep: 3 substeps" in info, info
    summary = tmp_path / "light.json"
    w, rec = recording_watcher(vbus)
    try:
        host = start_host(vbus, LIGHT, 60, summary)
        emu = start_emulator(vbus, "press", contact_point(LIGHT), 1.6)
        w.watch(60, until=lambda: emu.poll() is not None)
        erc, _, eerr = finish(emu)
        rc, out, err = interrupt(host)
    finally:
        w.close()
    assert rc == 0 and erc == 0, err + eerr
    # The same decision, to the digit: the host applies what scene-info prints.
    assert host_line(err) == info
    s = json.loads(summary.read_text())
    assert s["integrator"] == "symplectic_euler" and s["substeps"] == 3, s
    assert f"{s['step_bound_s']:.4g}" == f"{dt_max_of(info):.4g}", (s["step_bound_s"], info)
    assert s["step_bound_s"] > 1e-3 / 3
    # Repaired: a stable run, a real press, nothing exploded on the bus.
    assert s["patch_updates"] > 50 and s["propagation_steps"] == s["patch_updates"], err
    assert s["guard_events"] == 0, s["guard_last_event"]
    assert "run-time guard: no event" in out
    assert 1e-3 < s["peak_patch_displacement_m"] < 0.01, s
    rings = [m for m in rec.messages if isinstance(m, P.RingUpdate)]
    assert w.downloads and len(rings) > 5 and not stray_numbers(w, rec), stray_numbers(w, rec)[:3]


def test_the_host_refuses_the_scene_its_policy_refuses_with_the_line_scene_info_prints(vbus: VbusServer,
                                                                                       tmp_path: Path) -> None:
    rc, info = scene_info_line(LIGHT_REFUSE)
    assert rc == 3 and "policy refuse: refused" in info, info
    host = start_host(vbus, LIGHT_REFUSE, 10, tmp_path / "refused.json")
    rc, _, err = finish(host, 60)
    assert rc == 1, err
    assert host_line(err) == info
    assert "Traceback" not in err
