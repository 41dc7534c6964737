"""pytest fixtures for the virtual bus (import them into a test module: ``from hapticsim.vbus.testing import *``)."""

from __future__ import annotations

import os
from collections.abc import Iterator

import pytest

from hapticsim.vbus.control import VbusControl
from hapticsim.vbus.server_process import VbusServer, find_server_binary

__all__ = ["require_server_binary", "vbus_server", "vbus_control"]


def require_server_binary() -> None:
    """Skip (or, under tools/run-tests where HAPTICSIM_ROOT is set, fail) when hapticsim-vbus is not built."""
    if find_server_binary() is None:
        msg = "hapticsim-vbus is not built (cmake --preset host && cmake --build --preset host)"
        if os.environ.get("HAPTICSIM_ROOT"):
            pytest.fail(msg)
        pytest.skip(msg)


@pytest.fixture
def vbus_server() -> Iterator[VbusServer]:
    """A server with channels can0 (1 / 5 Mbit/s) and can1 (500 k / 2 Mbit/s) on a free loopback port."""
    require_server_binary()
    with VbusServer(channels=("can0", "can1:500000:2000000")) as srv:
        yield srv


@pytest.fixture
def vbus_control(vbus_server: VbusServer) -> Iterator[VbusControl]:
    with VbusControl("127.0.0.1", vbus_server.port) as ctl:
        yield ctl
