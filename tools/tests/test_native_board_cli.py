"""hapticsim-board-native as a process: its usage rules (exit 0 for --help, 2 with one line for bad usage), and a
real-time run on the virtual bus: the fast loop ticks at 10 kHz of wall time (ticks run + ticks skipped), the
tool pose arrives over the sensor link and is acknowledged with the board tick, and SIGTERM ends it with its
statistics line and status 0."""
from __future__ import annotations

import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "firmware" / "tools"))
from qemu_sensor_link import SensorLink  # noqa: E402

from hil_tests.devices import find_native_board  # noqa: E402
from hapticsim.vbus.server_process import VbusServer, find_server_binary  # noqa: E402

EXE = find_native_board()
pytestmark = pytest.mark.skipif(EXE is None, reason="hapticsim-board-native is not built (cmake --build --preset "
                                                    "host --target hapticsim-board-native)")


def run(*args: str) -> subprocess.CompletedProcess[str]:
    assert EXE is not None
    return subprocess.run([str(EXE), *args], capture_output=True, text=True, timeout=30)


def test_help_lists_every_option_with_its_default() -> None:
    r = run("--help")
    assert r.returncode == 0
    for opt in ("--bus-port", "--bus-host", "--channel", "--profile", "--sensor-port", "--max-catchup",
                "--connect-timeout", "--duration", "--stats-period"):
        assert opt in r.stdout
    assert "exit status" in r.stdout and "(default 100)" in r.stdout


@pytest.mark.parametrize("args,needle", [
    ((), "--bus-port is required"),
    (("--bus-port", "99999"), "--bus-port '99999': expected a TCP port 1..65535"),
    (("--bus-port", "5", "--bus-host", "192.168.1.2"), "expected a loopback address"),
    (("--bus-port", "5", "--max-catchup", "-3"), "--max-catchup '-3'"),
    (("--bus-port", "5", "--stats-period", "x"), "--stats-period 'x'"),
    (("--bogus",), "unknown option '--bogus'"),
])
def test_bad_usage_is_one_line_and_exit_2(args: tuple[str, ...], needle: str) -> None:
    r = run(*args)
    assert r.returncode == 2
    assert needle in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and r.stdout == ""


def test_no_bus_is_exit_1() -> None:
    with VbusServer(channels=("can0",)) as vbus:
        port = vbus.port
    r = run("--bus-port", str(port), "--connect-timeout", "0.5")   # the server is gone: nothing listens
    assert r.returncode == 1 and "not ready" in r.stderr


@pytest.mark.skipif(find_server_binary() is None, reason="hapticsim-vbus is not built")
def test_real_time_ticks_and_the_sensor_link() -> None:
    assert EXE is not None
    with VbusServer(channels=("can0",)) as vbus:
        p = subprocess.Popen([str(EXE), "--bus-port", str(vbus.port)], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
        try:
            assert p.stdout is not None
            ready = p.stdout.readline()
            m = re.match(r"NATIVE_READY bus=127\.0\.0\.1:\d+/can0 sensor_port=(\d+) tick_hz=10000 "
                         r"self_test_failures=0$", ready.strip())
            assert m, ready
            t0 = time.monotonic()
            with SensorLink() as link:
                link.connect("127.0.0.1", int(m.group(1)), timeout=5.0)
                first = link.wait_ack(link.send_pose((0.0, 0.0, 0.05), (0.0, 0.0, 1.0)), timeout=5.0)
                time.sleep(0.5)
                second = link.wait_ack(link.send_pose((0.0, 0.0, 0.05), (0.0, 0.0, 1.0)), timeout=5.0)
            # Board ticks between the two acknowledgements follow the wall clock at 10 kHz (a loaded machine
            # only delays the acknowledgement, which adds ticks): at least 0.5 s worth.
            assert second - first >= 5000
            time.sleep(max(0.0, 1.5 - (time.monotonic() - t0)))
            p.send_signal(signal.SIGTERM)
            out, err = p.communicate(timeout=10)
            wall = time.monotonic() - t0
        finally:
            if p.poll() is None:
                p.kill()
                p.communicate()
    assert p.returncode == 0, err
    final = [ln for ln in out.splitlines() if ln.startswith("NATIVE_STATS final")]
    assert final, out
    f = dict(kv.split("=", 1) for kv in final[0].split()[2:])
    ticks, skipped, device = int(f["ticks"]), int(f["skipped"]), int(f["device_ticks"])
    assert device == ticks and int(f["pose_samples"]) == 2 and f["sensor_clients"] == "1"
    # Ticks run plus ticks skipped are the wall time at 10 kHz (from the board's start, before t0).
    assert 10000 * wall * 0.98 <= ticks + skipped <= 10000 * (wall + 5.0)
    assert int(f["overruns"]) <= ticks
