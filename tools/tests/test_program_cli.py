"""Every program of the project keeps the command-line contract: --help exits 0 and states the exit statuses; an
unknown option is one line on stderr and exit status 2, never a traceback (nor a run of the program). Plus the
host's own cases: a --tool the scene lacks is exit 2, and a bus that refuses the channel is named as such."""
from __future__ import annotations

import os
import re
import socket
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
BUILD = Path(os.environ.get("HAPTICSIM_BUILD_DIR", REPO / "build" / "host"))

# The C++ programs, by their path in the build tree.
CPP_PROGRAMS = [
    "host/app/hapticsim",
    "host/app/hapticsim-app-bench",
    "host/mesh/hapticsim-scene-info",
    "host/mesh/bench/hapticsim-mesh-bench",
    "host/physics/hapticsim-physics-report",
    "host/contact/hapticsim-contact-reference",
    "host/cutting/stress/hapticsim-cut-stress",
    "host/contact/bench/hapticsim-contact-bench",
    "host/dds/hapticsim-dds-publish",
    "host/vbus/hapticsim-vbus",
    "host/vbus/hapticsim-vbus-echo",
    "host/vbus/hapticsim_vbus_bench",
    "firmware/board/host/hapticsim-board-native",
    "protocol/tools/protocol_frame_table",
]
# Every `python -m hapticsim.X` program (the console scripts of tools/pyproject.toml are among them).
PY_MODULES = [
    "scene_check", "emulator", "emulator.bench", "vbus", "vbus.uart_bridge", "demo", "fidelity", "fidelity.truth",
    "protocol.bench", "protocol.busload", "reports", "dds.listen", "dds.recorder", "dds.report", "dds.viewer", "soak",
]
EXIT_STATUSES = re.compile(r"exit (status|code)", re.IGNORECASE)


def cpp(rel: str) -> list[str]:
    exe = BUILD / rel
    if not (exe.is_file() and os.access(exe, os.X_OK)):
        pytest.skip(f"{rel} is not built in {BUILD}")
    return [str(exe)]


def python_module(name: str) -> list[str]:
    return [sys.executable, "-m", f"hapticsim.{name}"]


def run(cmd: list[str], *args: str) -> subprocess.CompletedProcess[str]:
    # cwd: a scratch folder, so a program that took an option for an output path leaves nothing in the checkout.
    return subprocess.run([*cmd, *args], capture_output=True, text=True, timeout=120, cwd=REPO / "build")


def assert_help(r: subprocess.CompletedProcess[str]) -> None:
    assert r.returncode == 0, r.stderr
    assert EXIT_STATUSES.search(r.stdout), r.stdout
    assert "Traceback" not in r.stdout + r.stderr


def assert_usage_error(r: subprocess.CompletedProcess[str], needle: str) -> None:
    assert r.returncode == 2, (r.returncode, r.stdout[-500:], r.stderr)
    assert "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], r.stderr


@pytest.fixture(autouse=True)
def _scratch() -> None:
    (REPO / "build").mkdir(exist_ok=True)


PROGRAMS = [("cpp", rel) for rel in CPP_PROGRAMS] + [("python", name) for name in PY_MODULES]


def command(kind: str, name: str) -> list[str]:
    return cpp(name) if kind == "cpp" else python_module(name)


@pytest.mark.parametrize("kind,name", PROGRAMS)
def test_help_states_the_exit_statuses(kind: str, name: str) -> None:
    assert_help(run(command(kind, name), "--help"))


@pytest.mark.parametrize("kind,name", PROGRAMS)
def test_an_unknown_option_is_one_line_and_exit_2(kind: str, name: str) -> None:
    assert_usage_error(run(command(kind, name), "--bogus-opt"), "--bogus-opt")


def test_run_demo_help_answers_without_setting_up_and_names_no_issue() -> None:
    if not (REPO / ".venv" / "bin" / "python").is_file():
        pytest.skip("no .venv: tools/run-demo would run tools/setup first")
    r = run([str(REPO / "tools" / "run-demo")], "--help")
    assert_help(r)
    assert "[setup]" not in r.stdout + r.stderr and "Building" not in r.stdout, r.stdout[:500]
    assert not re.search(r"issue|#\d", r.stdout, re.IGNORECASE), r.stdout


def test_host_help_lists_each_option_with_default_and_unit() -> None:
    r = run(cpp("host/app/hapticsim"), "--help")
    assert_help(r)
    for needle in ("--scene", "--bus", "--tool", "--seconds", "--ring-rate", "--approach", "--handshake-timeout",
                   "--dds-domain", "default 50", "(m)", " s ", "2 bad command line"):
        assert needle in r.stdout, needle
    assert "unknown option" not in r.stdout + r.stderr


def test_host_tool_the_scene_lacks_is_exit_2() -> None:
    r = run(cpp("host/app/hapticsim"), "--scene", str(REPO / "host" / "scenes" / "default.toml"), "--bus",
            "socketcand://127.0.0.1:1/can0", "--tool", "nope")
    assert_usage_error(r, "--tool 'nope'")
    assert "expected one of" in r.stderr


def test_host_names_the_buses_refusal_of_an_unknown_channel() -> None:
    from hapticsim.vbus.server_process import VbusServer
    from hapticsim.vbus.testing import require_server_binary

    require_server_binary()
    with VbusServer(channels=("can0",)) as vbus:
        r = run(cpp("host/app/hapticsim"), "--scene", str(REPO / "host" / "scenes" / "default.toml"), "--bus",
                f"socketcand://127.0.0.1:{vbus.port}/nope", "--seconds", "1")
    assert r.returncode == 1, r.stderr
    line = r.stderr.strip().splitlines()[-1]
    assert "the bus refused" in line and "unknown channel 'nope'" in line and "can0" in line, r.stderr
    assert "no virtual bus" not in r.stderr


def test_host_names_a_bus_nobody_listens_on() -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    r = run(cpp("host/app/hapticsim"), "--scene", str(REPO / "host" / "scenes" / "default.toml"), "--bus",
            f"socketcand://127.0.0.1:{port}/can0", "--seconds", "1")
    assert r.returncode == 1, r.stderr
    assert "Connection refused" in r.stderr.strip().splitlines()[-1], r.stderr
