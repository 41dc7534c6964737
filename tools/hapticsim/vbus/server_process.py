"""Start and stop the C++ virtual bus server (``hapticsim-vbus``) from Python, e.g. in pytest."""

from __future__ import annotations

import os
import select
import subprocess
import time
from collections.abc import Sequence
from pathlib import Path

BINARY_NAME = "hapticsim-vbus"
# Build directories searched, most preferred first (the presets' and the engineers' own).
_BUILD_DIRS = ("build/host", "build/vbus", "build/host-debug", "build/vbus-asan")


def repo_root() -> Path:
    env = os.environ.get("HAPTICSIM_ROOT")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[3]


def find_server_binary() -> Path | None:
    """``$HAPTICSIM_VBUS_BIN`` if set, else the first built ``hapticsim-vbus`` under the project's build dirs."""
    env = os.environ.get("HAPTICSIM_VBUS_BIN")
    if env:
        return Path(env) if Path(env).is_file() else None
    root = repo_root()
    for d in _BUILD_DIRS:
        p = root / d / "host" / "vbus" / BINARY_NAME
        if p.is_file() and os.access(p, os.X_OK):
            return p
    return None


class VbusServer:
    """A running ``hapticsim-vbus`` on 127.0.0.1 with a free port (``.port``); a context manager."""

    def __init__(self, channels: Sequence[str] = ("can0",), bitrate: int = 1_000_000, data_bitrate: int = 5_000_000,
                 extra_args: Sequence[str] = (), binary: Path | None = None, port: int = 0,
                 start_timeout: float = 10.0) -> None:
        self.binary = binary or find_server_binary()
        if self.binary is None:
            raise FileNotFoundError(
                f"{BINARY_NAME} not found: build it (cmake --preset host && cmake --build --preset host) "
                "or set HAPTICSIM_VBUS_BIN")
        self.args = [str(self.binary), "--port", str(port), "--channels", ",".join(channels),
                     "--bitrate", str(bitrate), "--data-bitrate", str(data_bitrate), *extra_args]
        self.start_timeout = start_timeout
        self.port = 0
        self._proc: subprocess.Popen[bytes] | None = None

    def start(self) -> VbusServer:
        self._proc = subprocess.Popen(self.args, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        assert self._proc.stdout is not None
        deadline = time.monotonic() + self.start_timeout
        line = b""
        while not line.endswith(b"\n"):
            left = deadline - time.monotonic()
            ready, _, _ = select.select([self._proc.stdout], [], [], max(left, 0))
            if not ready:
                self._discard()
                raise TimeoutError(f"{self.binary} printed no VBUS_PORT line within {self.start_timeout} s")
            chunk = os.read(self._proc.stdout.fileno(), 1)
            if not chunk:
                err = self._proc.stderr.read().decode(errors="replace") if self._proc.stderr else ""
                self._discard()
                raise RuntimeError(f"{self.binary} exited before listening: {err.strip()}")
            line += chunk
        text = line.decode().strip()
        if not text.startswith("VBUS_PORT="):
            self._discard()
            raise RuntimeError(f"{self.binary}: expected a 'VBUS_PORT=<port>' line, got '{text}'")
        self.port = int(text.split("=", 1)[1])
        return self

    def _discard(self) -> None:
        """Kill a server that failed to start; the caller reports why."""
        proc, self._proc = self._proc, None
        if proc is None:
            return
        if proc.poll() is None:
            proc.kill()
        proc.wait()
        for f in (proc.stdout, proc.stderr):
            if f is not None:
                f.close()

    def stop(self) -> None:
        """SIGTERM and wait. The server exits 0 on SIGTERM, so any other status (a sanitizer report, a crash) is
        raised here with its stderr: a test cannot pass over a server that failed."""
        proc = self._proc
        if proc is None:
            return
        self._proc = None
        killed = False
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
                killed = True
        err = proc.stderr.read().decode(errors="replace") if proc.stderr is not None else ""
        for f in (proc.stdout, proc.stderr):
            if f is not None:
                f.close()
        if killed:
            raise RuntimeError(f"{self.binary} did not stop on SIGTERM within 10 s")
        if proc.returncode != 0:
            raise RuntimeError(f"{self.binary} exited with status {proc.returncode}: {err.strip()[-4000:]}")

    @property
    def running(self) -> bool:
        return self._proc is not None and self._proc.poll() is None

    def __enter__(self) -> VbusServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
