"""The generated DBC loads in cantools and decodes the single-frame messages' signals like our codec does."""

from __future__ import annotations

from pathlib import Path

import cantools
import pytest

from hapticsim import protocol as p
from hapticsim.emulator.registers import f32_bits
from hapticsim.protocol import node_stream

DBC = Path(__file__).resolve().parents[2] / "protocol" / "generated" / "hapticsim.dbc"


@pytest.fixture(scope="module")
def db() -> cantools.database.can.Database:
    return cantools.database.load_file(str(DBC))


def test_every_message_is_in_the_dbc(db: cantools.database.can.Database) -> None:
    assert {m.frame_id for m in db.messages} == set(p.MESSAGES)
    for m in db.messages:
        assert m.is_fd
        assert m.name == p.MESSAGES[m.frame_id].NAME


def test_tool_state_signals(db: cantools.database.can.Database) -> None:
    msg = p.ToolState(tool=1, flags=p.ToolFlags.BUTTON_1, tick=123456, point=(0.01234, -0.0567, 0.1),
                      axis=(0.0, 0.6, -0.8), jaw=0.35)
    (can_id, data), = p.encode(msg)
    sig = db.get_message_by_frame_id(can_id).decode(data)
    assert sig["tool"] == 1 and sig["tick"] == 123456
    assert sig["point_0"] == pytest.approx(0.01234, abs=1e-5)
    assert sig["point_1"] == pytest.approx(-0.0567, abs=1e-5)
    assert sig["axis_2"] == pytest.approx(-0.8, abs=1e-4)
    assert sig["jaw"] == pytest.approx(0.35, abs=1e-4)


def test_enum_and_fixed_point_signals(db: cantools.database.can.Database) -> None:
    (can_id, data), = p.encode(p.HeartbeatBoard(state=p.BoardState.IN_CONTACT, seq=5, uptime=99))
    sig = db.get_message_by_frame_id(can_id).decode(data)
    assert str(sig["state"]) == "in_contact" and sig["uptime"] == 99
    (can_id, data), = p.encode(p.ForceReport(force=(1.5, -2.25, 0.0), normal=3.0))
    sig = db.get_message_by_frame_id(can_id).decode(data)
    assert sig["force_0"] == pytest.approx(1.5) and sig["force_1"] == pytest.approx(-2.25)
    assert sig["normal"] == pytest.approx(3.0)


def test_patch_state_stream(db: cantools.database.can.Database) -> None:
    scale, nodes = node_stream.pack([(0.001 * i, -0.0005, 0.0) for i in range(19)])
    (can_id, data), = p.encode(p.PatchState(patch_id=7, seq=3, tick=500, first_node=0, scale=scale, nodes=nodes))
    sig = db.get_message_by_frame_id(can_id).decode(data)
    assert sig["patch_id"] == 7 and sig["count"] == 19
    assert sig["nodes_18_d_0"] == nodes[18].d[0]
    assert sig["nodes_5_d_1"] == nodes[5].d[1]


def test_register_reply_and_time_sync(db: cantools.database.can.Database) -> None:
    # f32 registers are float signals, multiplexed by the register id: 8.0 N reads as 8.0, not its bit pattern.
    (can_id, data), = p.encode(p.RegisterReply(reg=p.Register.FORCE_LIMIT, seq=2, status=p.RegisterStatus.OUT_OF_RANGE,
                                               value=f32_bits(8.0)))
    sig = db.get_message_by_frame_id(can_id).decode(data)
    assert str(sig["reg"]) == "force_limit" and str(sig["status"]) == "out_of_range"
    assert sig["value_force_limit"] == 8.0
    (can_id, data), = p.encode(p.RegisterWrite(reg=p.Register.WATCHDOG_TIMEOUT, seq=3, value=250))
    assert db.get_message_by_frame_id(can_id).decode(data)["value_watchdog_timeout"] == 250
    (can_id, data), = p.encode(p.TimeSyncReply(host_time=1_700_000_000_123_456, board_tick=42))
    sig = db.get_message_by_frame_id(can_id).decode(data)
    assert sig["host_time"] == 1_700_000_000_123_456 and sig["board_tick"] == 42
    assert db.get_message_by_name("time_sync_request").get_signal_by_name("host_time").maximum == 2**64 - 1
