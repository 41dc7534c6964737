"""The Python side of the socketcand text elements (wire.py) and the server launcher's error paths."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from hapticsim.vbus.server_process import VbusServer
from hapticsim.vbus.testing import require_server_binary
from hapticsim.vbus.wire import FD_LENGTHS, ElementReader, WireFrame, format_frame, format_send, parse_frame


def test_reader_splits_streams_and_discards_garbage() -> None:
    r = ElementReader(max_element=64)
    r.feed(b"junk< hi >< frame 1")
    assert r.elements() == ["hi"]
    r.feed(b"23 1.000000 00 ><" + b"x" * 100)
    assert r.elements() == ["frame 123 1.000000 00"]
    r.feed(b"< open < ok >")
    assert r.elements() == ["ok"]
    assert r.discarded == 4 + 101 + 7


frames = st.builds(
    lambda ext, fd, brs, ident, data, ts: WireFrame(
        arbitration_id=ident & (0x1FFFFFFF if ext else 0x7FF), data=data, is_extended_id=ext, is_fd=fd,
        bitrate_switch=fd and brs, timestamp=ts),
    st.booleans(), st.booleans(), st.booleans(), st.integers(0, 0x1FFFFFFF),
    st.sampled_from(FD_LENGTHS).flatmap(lambda n: st.binary(min_size=n, max_size=n)),
    st.integers(0, 2**31).map(lambda us: us / 1e6),
).filter(lambda f: f.is_fd or len(f.data) <= 8)


@given(frames)
def test_frame_elements_round_trip(f: WireFrame) -> None:
    r = ElementReader()
    r.feed(format_frame(f).encode())
    (inner,) = r.elements()
    g = parse_frame(inner)
    assert g is not None
    assert (g.arbitration_id, g.data, g.is_extended_id, g.is_fd, g.bitrate_switch) == (
        f.arbitration_id, f.data, f.is_extended_id, f.is_fd, f.bitrate_switch)
    assert g.timestamp == pytest.approx(f.timestamp, abs=1e-6)


def test_send_elements_and_their_errors() -> None:
    assert format_send(WireFrame(0x12, b"\x01\x0a")) == "< send 012 2 01 0A >"
    assert format_send(WireFrame(0x12, bytes(12), is_fd=True, bitrate_switch=True)) == \
        "< fdsend 012 1 C " + "00" * 12 + " >"
    with pytest.raises(ValueError, match="classic CAN data length 9"):
        format_send(WireFrame(1, bytes(9)))
    with pytest.raises(ValueError, match="CAN FD data length 13"):
        format_send(WireFrame(1, bytes(13), is_fd=True))
    with pytest.raises(ValueError, match="standard arbitration_id 0x800"):
        format_send(WireFrame(0x800, b""))
    with pytest.raises(ValueError, match="must have 3 or 8 hex digits"):
        parse_frame("frame 12 1.0 00")
    assert parse_frame("ok") is None


def test_server_launcher_reports_bad_options() -> None:
    require_server_binary()
    with pytest.raises(RuntimeError, match=r"option --bitrate value '2000001': expected an integer 0..1000000"):
        VbusServer(bitrate=2_000_001).start()
    with pytest.raises(RuntimeError, match=r"channel 'can0' given twice"):
        VbusServer(channels=("can0", "can0")).start()
