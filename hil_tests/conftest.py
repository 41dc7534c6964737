"""Fixtures of the hardware-in-the-loop bench.

    python -m pytest hil_tests                       # --device emulator (default)
    python -m pytest hil_tests --device native       # the firmware application built for the host, on the bus
    python -m pytest hil_tests --device qemu         # the firmware image in QEMU, UART0 bridged to the bus
    python -m pytest hil_tests --device can --can-interface socketcan --can-channel can0 --can-fd

Each test gets a fresh bench: its own virtual bus server on a free 127.0.0.1 port, its own device process and
a host driver, all stopped by the fixture's finaliser (also when the test fails). With --device can the bus and
the board are real and already running; nothing is started.
"""
from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import can
import pytest


from . import can_config
from .bench import Bench, contact_centre, make_patch
from .devices import DeviceUnavailable, DeviceUnderTest, EmulatorDevice, NativeDevice, QemuDevice, RealCanDevice
from .host_driver import HostTimeout
from .report import BenchReport

REPO = Path(__file__).resolve().parents[1]
_REPORT: BenchReport | None = None


def pytest_addoption(parser: pytest.Parser) -> None:
    g = parser.getgroup("hil", "hardware-in-the-loop bench")
    g.addoption("--device", choices=("emulator", "native", "qemu", "can"), default="emulator",
                help="device under test (default emulator)")
    g.addoption("--hil-report", default=None, help="report directory (default build/hil-report/<device>)")
    g.addoption("--can-interface", default=None, help="python-can interface of the real bus (--device can)")
    g.addoption("--can-channel", default=None, help="python-can channel of the real bus")
    g.addoption("--can-bitrate", default=None, help="arbitration bitrate, bit/s (default 1000000)")
    g.addoption("--can-data-bitrate", default=None, help="CAN FD data bitrate, bit/s (default 5000000)")
    g.addoption("--can-fd", action="store_true", help="the real bus runs CAN FD")
    # The same as one string: HAPTICSIM_HIL_CAN="interface=socketcan,channel=can0,fd=1" (hil_tests/can_config.py)


def _report_dir(config: pytest.Config) -> Path:
    d = config.getoption("--hil-report")
    return Path(d) if d else REPO / "build" / "hil-report" / str(config.getoption("--device"))


def pytest_configure(config: pytest.Config) -> None:
    global _REPORT
    _REPORT = BenchReport(_report_dir(config), config.getoption("--device"))


def pytest_runtest_logreport(report: pytest.TestReport) -> None:
    if _REPORT is None or not report.nodeid.startswith("hil_tests/"):
        return
    if report.when == "call" or report.outcome != "passed":
        outcome = report.outcome
        if report.when != "call" and outcome == "failed":
            outcome = "error"
        msg = ""
        if hasattr(report, "wasxfail"):
            outcome = "xfailed" if report.skipped else "xpassed"
            msg = f"expected failure: {report.wasxfail}"
        elif report.skipped and isinstance(report.longrepr, tuple):
            msg = str(report.longrepr[2])
        elif report.failed:
            msg = str(report.longreprtext)
        _REPORT.outcome(report.nodeid, outcome, report.duration, msg)


def pytest_sessionfinish(session: pytest.Session) -> None:
    if _REPORT is not None and _REPORT.outcomes:
        path = _REPORT.write()
        tr = session.config.pluginmanager.get_plugin("terminalreporter")
        if tr is not None:
            tr.write_line(f"HIL report: {path}")


@pytest.fixture(scope="session")
def bench_report() -> BenchReport:
    assert _REPORT is not None
    return _REPORT


@pytest.fixture(scope="session")
def device_kind(request: pytest.FixtureRequest) -> str:
    return str(request.config.getoption("--device"))


def _make_device(kind: str) -> DeviceUnderTest:
    c = contact_centre(make_patch())
    above = (float(c[0]), float(c[1]), float(c[2]) + 0.01)   # power-up pose: 10 mm above the contact face
    if kind == "emulator":
        return EmulatorDevice(above)
    if kind == "native":
        return NativeDevice(above)
    if kind == "qemu":
        return QemuDevice(above)
    return RealCanDevice()


class _Rig:
    """What a test module shares: the bus server, the device process and the host (starting a device
    process costs seconds on a loaded machine; a fresh one per test would blow the suite's time budget)."""

    def __init__(self, kind: str, log_dir: Path) -> None:
        self.kind = kind
        self.log_dir = log_dir
        self.server: Any = None
        self.ctl: Any = None
        self.device: DeviceUnderTest | None = None
        self.bench: Bench | None = None

    def start(self) -> None:
        from hapticsim.vbus.control import VbusControl
        from hapticsim.vbus.server_process import VbusServer
        self.server = VbusServer(channels=("can0",)).start()
        self.ctl = VbusControl("127.0.0.1", self.server.port)
        self.device = _make_device(self.kind)
        self.device.start(self.server.port, "can0", self.log_dir)
        bus = can.Bus(interface="hapticsim_vbus", host="127.0.0.1", port=self.server.port, channel="can0")
        self.bench = Bench(self.device, bus, "fd", self.ctl, "can0")

    def stop(self) -> None:
        if self.bench is not None:
            self.bench.close()
            self.bench = None
        if self.device is not None:
            self.device.stop()
            self.device = None
        if self.ctl is not None:
            self.ctl.close()
            self.ctl = None
        if self.server is not None:
            self.server.stop()
            self.server = None


@pytest.fixture(scope="module")
def rig(request: pytest.FixtureRequest, device_kind: str) -> Iterator[_Rig | None]:
    if device_kind == "can":
        yield None
        return
    from hapticsim.vbus.server_process import find_server_binary
    if find_server_binary() is None:
        msg = "hapticsim-vbus is not built (cmake --preset host && cmake --build --preset host)"
        if os.environ.get("HAPTICSIM_ROOT"):
            pytest.fail(msg)
        pytest.skip(msg)
    r = _Rig(device_kind, _report_dir(request.config) / "logs" / request.node.name.replace("/", "_"))
    try:
        try:
            r.start()
        except DeviceUnavailable as e:
            pytest.skip(str(e))
        assert r.bench is not None
        if device_kind in ("native", "qemu"):
            r.bench.require_protocol()
        yield r
    finally:
        r.stop()


@pytest.fixture
def bench(request: pytest.FixtureRequest, device_kind: str, rig: _Rig | None) -> Iterator[Bench]:
    if device_kind == "can":
        try:
            cfg = can_config.from_pytest(request.config)
        except can_config.CanConfigError as e:
            pytest.fail(str(e), pytrace=False)
        if cfg is None:
            pytest.skip("--device can: no real bus configured (--can-interface and --can-channel, or "
                        f"{can_config.ENV}); a real board on a real bus is needed")
        b = Bench(RealCanDevice(), cfg.open_bus(), cfg.profile, None, None)
        try:
            b.reset()
            yield b
        finally:
            b.close()
        return
    assert rig is not None
    if rig.device is None or not rig.device.alive():
        # A previous test left the device dead: that test failed on it; this one gets a new device.
        rig.stop()
        rig.start()
    assert rig.bench is not None
    try:
        rig.bench.reset()
    except HostTimeout:
        # The device runs but no longer answers (a previous test left it so, and failed on it): this test
        # gets a new device rather than inheriting the fault.
        rig.stop()
        rig.start()
        assert rig.bench is not None
        rig.bench.reset()
    yield rig.bench
    assert rig.device is not None
    alive = rig.device.alive()
    rig.ctl.clear_faults("can0")
    assert alive, f"the device process died during the test (see {rig.log_dir})"


@pytest.fixture
def armed(bench: Bench) -> Bench:
    """Handshake done, watchdog relaxed for the shared machine, patch loaded, heartbeat running: ready."""
    bench.bring_up()
    return bench


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    del config
    # Slow-first is not needed; keep file order. A hard timeout on every HIL test (no hangs in CI).
    for it in items:
        if it.nodeid.startswith("hil_tests/") and it.get_closest_marker("timeout") is None:
            it.add_marker(pytest.mark.timeout(60))


