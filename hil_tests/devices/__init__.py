"""Device adapters: how the bench starts, moves and stops each kind of device under test.

The tests only see `DeviceUnderTest`; `--device` picks the adapter. A capability the adapter lacks (moving
the instrument, injecting bus faults) makes the tests that need it skip with the reason.
"""
from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import IO

from hapticsim.vbus.uart_bridge import board_accepted_ids

from .sensor_motion import DeviceTimeMotion, load_sensor_link

REPO = Path(__file__).resolve().parents[2]


class DeviceUnavailable(RuntimeError):
    """The device cannot be brought up here; the message is the skip reason."""


class DeviceUnderTest:
    name = "abstract"
    can_move = False          # the bench can move the instrument (a scripted tool)
    on_virtual_bus = True     # bus faults can be injected
    patches_known = False     # patch download is known to be supported (else a silent board is a skip)
    # How much longer than nominal the host's waits may take (HostDriver.time_scale): only bounds a hang.
    time_scale = 1.0
    # The identifiers the board's CAN acceptance filter lets in (None: every frame on the bus reaches it).
    accepted_ids: frozenset[int] | None = None

    def start(self, bus_port: int, channel: str, log_dir: Path) -> None:
        raise NotImplementedError

    def stop(self) -> None:
        raise NotImplementedError

    def alive(self) -> bool:
        return True

    def move(self, point: tuple[float, float, float], seconds: float) -> None:
        raise DeviceUnavailable(f"device {self.name}: the bench cannot move its instrument")


def _stop_process(p: subprocess.Popen[bytes] | None, quit_stdin: bool = False) -> int | None:
    if p is None:
        return None
    if p.poll() is None and quit_stdin and p.stdin is not None:
        try:
            p.stdin.write(b"quit\n")
            p.stdin.flush()
            p.wait(timeout=3.0)
        except (OSError, subprocess.TimeoutExpired):
            pass
    if p.poll() is None:
        p.terminate()
        try:
            p.wait(timeout=3.0)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(timeout=3.0)
    for s in (p.stdin, p.stdout):
        if s is not None:
            try:
                s.close()
            except OSError:
                pass
    return p.returncode


def _wait_line(stream: IO[bytes], token: bytes, timeout: float, what: str, proc: subprocess.Popen[bytes]) -> None:
    import select
    deadline = time.monotonic() + timeout
    buf = b""
    while token not in buf:
        left = deadline - time.monotonic()
        if left <= 0 or proc.poll() is not None:
            raise DeviceUnavailable(f"{what}: no '{token.decode()}' within {timeout:.0f} s "
                                    f"(exit code {proc.poll()})")
        r, _, _ = select.select([stream], [], [], min(left, 0.2))
        if r:
            chunk = os.read(stream.fileno(), 4096)
            if not chunk:
                continue
            buf += chunk


class EmulatorDevice(DeviceUnderTest):
    """The Python emulator in its own process (hil_tests/devices/emulator_board.py), real time."""

    name = "emulator"
    can_move = True
    patches_known = True

    def __init__(self, start_point: tuple[float, float, float]) -> None:
        self.start_point = start_point
        self.proc: subprocess.Popen[bytes] | None = None
        self.log: IO[bytes] | None = None
        self.log_path: Path | None = None

    def start(self, bus_port: int, channel: str, log_dir: Path) -> None:
        log_dir.mkdir(parents=True, exist_ok=True)
        self.log_path = log_dir / "emulator-device.log"
        self.log = open(self.log_path, "wb")
        env = dict(os.environ, OPENBLAS_NUM_THREADS="1", PYTHONPATH=str(REPO))
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "hil_tests.devices.emulator_board", "--bus-port", str(bus_port),
             "--channel", channel, "--start", ",".join(f"{v:.6f}" for v in self.start_point)],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self.log, cwd=REPO, env=env)
        assert self.proc.stdout is not None
        _wait_line(self.proc.stdout, b"DEVICE_READY", 30.0, "emulator device", self.proc)

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def move(self, point: tuple[float, float, float], seconds: float) -> None:
        assert self.proc is not None and self.proc.stdin is not None
        self.proc.stdin.write(f"move {point[0]:.7f} {point[1]:.7f} {point[2]:.7f} {seconds:.4f}\n".encode())
        self.proc.stdin.flush()

    def stop(self) -> None:
        _stop_process(self.proc, quit_stdin=True)
        self.proc = None
        if self.log is not None:
            self.log.close()
            self.log = None


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def find_qemu_image() -> Path | None:
    env = os.environ.get("HAPTICSIM_QEMU_ELF")
    if env:
        return Path(env) if Path(env).is_file() else None
    for d in ("build/hil-qemu", "build/fw-qemu"):
        p = REPO / d / "firmware" / "board" / "qemu-mps2-an386" / "hapticsim_fw_qemu.elf"
        if p.is_file():
            return p
    return None


class SensorLinkDevice(DeviceUnderTest):
    """A firmware board without encoders whose tool pose the bench sends on the sensor link
    (firmware/board/qemu-mps2-an386/SENSOR_LINK.md), timed in device time (sensor_motion.DeviceTimeMotion)."""

    def __init__(self, start_point: tuple[float, float, float], loop_rate_hz: float) -> None:
        self.start_point = start_point
        self.loop_rate_hz = loop_rate_hz
        self.motion: DeviceTimeMotion | None = None
        self.link: object | None = None
        self.no_motion = f"device {self.name}: not started"
        self.can_move = False

    def _connect_link(self, port: int, timeout: float, what: str) -> object:
        """The connected sensor-link client; DeviceUnavailable (after stop()) when there is none."""
        try:
            mod = load_sensor_link()
        except FileNotFoundError as e:
            self.stop()
            raise DeviceUnavailable(f"device {self.name}: {e}; the bench cannot move the instrument") from None
        link = mod.SensorLink()
        try:
            link.connect("127.0.0.1", port, timeout=timeout)
        except Exception as e:
            self.stop()
            raise DeviceUnavailable(f"{what} (127.0.0.1:{port}): {e}") from None
        self.link = link
        return link

    def _motion_ok(self) -> bool:
        return self.motion is None or self.motion.error is None

    def move(self, point: tuple[float, float, float], seconds: float) -> None:
        if self.motion is None:
            raise DeviceUnavailable(self.no_motion)
        if self.motion.error is not None:
            raise AssertionError(self.motion.error)
        self.motion.move(point, seconds)

    def _stop_motion(self) -> None:
        if self.motion is not None:
            self.motion.stop()      # closes the link too
            self.motion = None
        elif self.link is not None:
            self.link.close()       # type: ignore[attr-defined]
        self.link = None
        self.can_move = False


class QemuDevice(SensorLinkDevice):
    """The firmware image in qemu-system-arm -M mps2-an386 (scenario `run`, 10 kHz SysTick): UART0 bridged to
    the bus, UART1 the sensor link that carries the tool pose (the image has no encoders; the bench plays the
    mechanism and the hand, in device time: hil_tests/devices/sensor_motion.py)."""

    name = "qemu"
    patches_known = True
    # QEMU with -icount runs below real time when the machine is loaded (CI's 2 cores also run the host
    # side and the bridge), and every frame crosses the UART bridge twice: on a loaded machine a reply takes
    # many times as long as on an idle one.
    time_scale = 3.0
    accepted_ids = board_accepted_ids()   # the UART bridge plays the filter the STM32 image programs

    def __init__(self, start_point: tuple[float, float, float], loop_rate_hz: float = 10000.0) -> None:
        super().__init__(start_point, loop_rate_hz)
        self.qemu: subprocess.Popen[bytes] | None = None
        self.bridge: subprocess.Popen[bytes] | None = None
        self.logs: list[IO[bytes]] = []
        self.image: Path | None = None

    def start(self, bus_port: int, channel: str, log_dir: Path) -> None:
        import shutil
        elf = find_qemu_image()
        if elf is None:
            raise DeviceUnavailable("no QEMU firmware image: build it with `cmake --preset fw-qemu -B build/hil-qemu "
                                    "&& cmake --build build/hil-qemu` or set HAPTICSIM_QEMU_ELF")
        self.image = elf
        qemu = shutil.which("qemu-system-arm")
        if qemu is None:
            raise DeviceUnavailable("qemu-system-arm is not installed")
        log_dir.mkdir(parents=True, exist_ok=True)
        uart0, uart1 = free_port(), free_port()
        qlog = open(log_dir / "qemu.log", "wb")
        blog = open(log_dir / "uart-bridge.log", "wb")
        self.logs = [qlog, blog]
        # DESIGN.md's traps: -nic none; no wait=off on the serial sockets (it drops early bytes). QEMU serves
        # both and waits for UART0's client, then UART1's, before the guest starts. -icount shift=0: the
        # board's clock is the instruction count, so a descheduled QEMU only slows device time down.
        self.qemu = subprocess.Popen(
            [qemu, "-M", "mps2-an386", "-nographic", "-nic", "none", "-monitor", "none", "-icount", "shift=0",
             "-serial", f"tcp:127.0.0.1:{uart0},server=on", "-serial", f"tcp:127.0.0.1:{uart1},server=on",
             "-semihosting-config", "enable=on,target=native,arg=run", "-kernel", str(elf)],
            stdin=subprocess.DEVNULL, stdout=qlog, stderr=qlog)
        env = dict(os.environ, PYTHONPATH=str(REPO))
        self.bridge = subprocess.Popen(
            [sys.executable, "-m", "hapticsim.vbus.uart_bridge", "--serial-port", str(uart0),
             "--bus-port", str(bus_port), "--channel", channel],
            stdin=subprocess.DEVNULL, stdout=blog, stderr=blog, cwd=REPO, env=env)
        link = self._connect_link(uart1, 30.0, f"QEMU did not serve UART1 (see {log_dir}/qemu.log)")
        motion = DeviceTimeMotion(link, self.start_point, self.loop_rate_hz)
        try:
            motion.start(timeout=15.0)
            self.motion = motion
            self.can_move = True
        except Exception as e:
            # An image without the sensor link (older firmware): the link and register tests still run; the
            # contact tests skip with this reason. The socket stays connected (QEMU's guest waits for it).
            self.no_motion = (f"device qemu: the image {elf.name} does not acknowledge tool-pose samples on its "
                              f"sensor link (UART1): {e}")
        self._wait_started(log_dir)

    def _wait_started(self, log_dir: Path) -> None:
        time.sleep(0.3)
        if self.qemu is None or self.bridge is None or self.qemu.poll() is not None or self.bridge.poll() is not None:
            q, b = (self.qemu.poll() if self.qemu else None), (self.bridge.poll() if self.bridge else None)
            self.stop()
            raise DeviceUnavailable(f"QEMU (exit {q}) or the UART bridge (exit {b}) stopped at start-up; "
                                    f"see {log_dir}/qemu.log and uart-bridge.log")

    def alive(self) -> bool:
        procs_up = all(p is not None and p.poll() is None for p in (self.qemu, self.bridge))
        return procs_up and self._motion_ok()

    def stop(self) -> None:
        self._stop_motion()
        _stop_process(self.bridge)
        _stop_process(self.qemu)
        self.bridge = self.qemu = None
        for f in self.logs:
            f.close()
        self.logs = []


NATIVE_BUILD_DIRS = ("build/host", "build/host-debug")


def find_native_board() -> Path | None:
    """hapticsim-board-native: HAPTICSIM_NATIVE_BIN, else the host build's (cmake --preset host)."""
    env = os.environ.get("HAPTICSIM_NATIVE_BIN")
    if env:
        return Path(env) if Path(env).is_file() and os.access(env, os.X_OK) else None
    for d in NATIVE_BUILD_DIRS:
        p = REPO / d / "firmware" / "board" / "host" / "hapticsim-board-native"
        if p.is_file() and os.access(p, os.X_OK):
            return p
    return None


class NativeDevice(SensorLinkDevice):
    """The firmware application built for the host (firmware/board/host: hapticsim-board-native), on the bus as
    a node of its own, its fast loop ticking in real time at 10 kHz; the tool pose comes over its sensor link (the
    QEMU image's UART1 protocol on a loopback TCP port), timed in device time like QEMU's
    (hil_tests/devices/sensor_motion.py)."""

    name = "native"
    patches_known = True
    # Real time like the emulator and a real board; a descheduled board skips ticks (counted on its stats
    # line), which only slows device time.
    time_scale = 1.0

    def __init__(self, start_point: tuple[float, float, float], loop_rate_hz: float = 10000.0) -> None:
        super().__init__(start_point, loop_rate_hz)
        self.proc: subprocess.Popen[bytes] | None = None
        self.log: IO[bytes] | None = None
        self.log_path: Path | None = None
        self.binary: Path | None = None

    def start(self, bus_port: int, channel: str, log_dir: Path) -> None:
        exe = find_native_board()
        if exe is None:
            raise DeviceUnavailable("hapticsim-board-native is not built: cmake --preset host && cmake --build "
                                    "--preset host --target hapticsim-board-native, or set HAPTICSIM_NATIVE_BIN")
        self.binary = exe
        log_dir.mkdir(parents=True, exist_ok=True)
        self.log_path = log_dir / "native-board.log"
        self.log = open(self.log_path, "wb")
        # Its stdout is the log file (a pipe nobody reads would fill up and stall the tick loop).
        self.proc = subprocess.Popen(
            [str(exe), "--bus-port", str(bus_port), "--channel", channel, "--sensor-port", "0",
             "--stats-period", "5"], stdin=subprocess.DEVNULL, stdout=self.log, stderr=self.log, cwd=REPO)
        sensor_port = self._wait_ready(30.0)
        link = self._connect_link(sensor_port, 10.0, f"device native: no sensor link (see {self.log_path})")
        motion = DeviceTimeMotion(link, self.start_point, self.loop_rate_hz)
        try:
            motion.start(timeout=10.0)
        except Exception:
            self.stop()
            raise
        self.motion = motion
        self.can_move = True

    def _wait_ready(self, timeout: float) -> int:
        assert self.proc is not None and self.log_path is not None
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            text = self.log_path.read_text(errors="replace")
            for line in text.splitlines():
                if line.startswith("NATIVE_READY "):
                    fields = dict(kv.split("=", 1) for kv in line.split()[1:] if "=" in kv)
                    return int(fields["sensor_port"])
            if self.proc.poll() is not None:
                break
            time.sleep(0.05)
        code = self.proc.poll()
        tail = self.log_path.read_text(errors="replace")[-400:]
        self.stop()
        raise DeviceUnavailable(f"device native: no NATIVE_READY within {timeout:.0f} s (exit code {code}): {tail}")

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None and self._motion_ok()

    def stop(self) -> None:
        self._stop_motion()
        # SIGTERM: the board prints its final statistics line (ticks, overruns, skipped) into the log.
        _stop_process(self.proc)
        self.proc = None
        if self.log is not None:
            self.log.close()
            self.log = None


class RealCanDevice(DeviceUnderTest):
    """A real board on a real bus: already powered and running; the bench neither starts nor stops it."""

    name = "can"
    on_virtual_bus = False

    def start(self, bus_port: int, channel: str, log_dir: Path) -> None:
        return None

    def stop(self) -> None:
        return None
