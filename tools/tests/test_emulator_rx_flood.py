"""A flood of rejected frames (a babbling node) is counted in full, but the emulator's log does not grow with it."""
from __future__ import annotations

import logging

import pytest

from hapticsim.emulator.device import RX_ERROR_LOGS_PER_S, Device


def test_a_flood_of_rx_errors_is_counted_whole_and_logged_sparsely(caplog: pytest.LogCaptureFixture) -> None:
    dev = Device()
    with caplog.at_level(logging.WARNING, logger="hapticsim.emulator"):
        for i in range(5000):
            dev.rx_error(f"frame 0x7F0 #{i}: CAN id 0x7F0 is not part of the message set")
    assert dev.rx_errors == 5000
    lines = [r for r in caplog.records if r.getMessage().startswith("rx error")]
    assert 1 <= len(lines) <= 2 * RX_ERROR_LOGS_PER_S, len(lines)
    assert "#0:" in lines[0].getMessage()  # the first of a flood is always logged
    assert dev.last_reason.endswith("message set") and "#4999" in dev.last_reason
