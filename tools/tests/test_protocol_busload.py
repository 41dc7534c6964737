"""Bus-load calculator: frame lengths with worst-case stuffing, profile totals against their limits, and agreement
of its frame counts with the codec's actual segmentation."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import pytest

from hapticsim import protocol as p
from hapticsim.protocol import busload


def test_classic_worst_case_frame_lengths() -> None:
    # Textbook worst cases (11-bit id, incl. 3-bit intermission): 0 bytes 55 bits, 8 bytes 135 bits.
    assert busload.classic_frame_bits(0) == 55
    assert busload.classic_frame_bits(8) == 135
    with pytest.raises(ValueError):
        busload.classic_frame_bits(9)


def test_fd_frame_lengths() -> None:
    nom, dat = busload.fd_frame_bits(64)
    assert nom == 33
    # 5 + 512 data/control bits, 129 dynamic stuff bits after BRS, 4 + 21 + 7 CRC field, 1 delimiter.
    assert dat == 679
    assert busload.frame_time_us(64, True, 1e6, 5e6) == pytest.approx(33 + 679 / 5)
    # CRC-17 below 17 bytes, CRC-21 above: the step shows.
    assert busload.fd_frame_bits(20)[1] - busload.fd_frame_bits(16)[1] > 32
    with pytest.raises(ValueError):
        busload.fd_frame_bits(13)
    times = [busload.frame_time_us(n, True, 1e6, 5e6) for n in busload.FD_LENGTHS]
    assert times == sorted(times)


def _frame_table_binary() -> Path | None:
    """``$HAPTICSIM_FRAME_TABLE_BIN`` if set, else the first built ``protocol_frame_table`` under the build dirs."""
    env = os.environ.get("HAPTICSIM_FRAME_TABLE_BIN")
    if env:
        return Path(env)
    root = busload.FRAME_BITS_TABLE.parents[2]
    for d in ("build/host", "build/host-debug"):
        path = root / d / "protocol" / "tools" / "protocol_frame_table"
        if path.is_file() and os.access(path, os.X_OK):
            return path
    return None


def test_every_length_matches_the_cpp_model() -> None:
    binary = _frame_table_binary()
    if binary is None:
        pytest.skip("protocol_frame_table is not built (cmake --build --preset host), or set HAPTICSIM_FRAME_TABLE_BIN")
    printed = subprocess.run([str(binary)], check=True, capture_output=True, text=True).stdout
    assert printed == busload.FRAME_BITS_TABLE.read_text(), "stale table: regenerate with protocol_frame_table"
    cpp = json.loads(printed)
    for n in range(9):
        assert busload.classic_frame_bits(n) == cpp["classic"]["nominal_bits"][n], n
    for n in range(65):
        # A length between CAN FD data lengths is sent padded to the next one.
        assert busload.fd_frame_bits(busload.fd_round_up(n)) == (cpp["fd_brs"]["nominal_bits"][n],
                                                                 cpp["fd_brs"]["data_bits"][n]), n


@pytest.mark.parametrize("name", sorted(p.PROFILES))
def test_profiles_stay_under_their_limits(name: str) -> None:
    prof = p.PROFILES[name]
    rows = busload.profile_load(prof, busload.shapes_from_messages(p.MESSAGES))
    total = sum(r.load for r in rows)
    assert 0.05 < total <= float(prof["load_limit"])  # type: ignore[arg-type]


def test_default_profile_carries_32_node_state_at_1khz() -> None:
    prof = p.PROFILES["fd"]
    assert prof["rates"]["patch_state"] == 1000 and prof["rates"]["tool_state"] == 1000  # type: ignore[index]
    assert prof["nodes"]["patch_state"] >= 32  # type: ignore[index]
    total = sum(r.load for r in busload.profile_load(prof, busload.shapes_from_messages(p.MESSAGES)))
    assert total <= 0.40


def test_doubling_a_rate_doubles_its_load() -> None:
    prof = dict(p.PROFILES["classic"])
    shapes = busload.shapes_from_messages(p.MESSAGES)
    base = {r.message: r.load for r in busload.profile_load(prof, shapes)}
    prof["rates"] = dict(prof["rates"])  # type: ignore[call-overload]
    prof["rates"]["tool_state"] *= 2  # type: ignore[index]
    doubled = {r.message: r.load for r in busload.profile_load(prof, shapes)}
    assert doubled["tool_state"] == pytest.approx(2 * base["tool_state"])
    assert doubled["fault"] == base["fault"]


@pytest.mark.parametrize("profile", ["fd", "classic"])
def test_frame_counts_match_the_codec(profile: str) -> None:
    for cls in p.MESSAGES.values():
        msg = cls()
        payload, _ = p.encode_payload(msg)
        frames = p.encode(msg, profile)
        lengths = busload.frame_lengths(len(payload), p.is_multi_frame(cls, profile), profile == "fd")
        assert lengths == [len(d) for _, d in frames], cls.NAME


def test_cli_prints_every_profile(capsys: pytest.CaptureFixture[str]) -> None:
    assert busload.main([]) == 0
    out = capsys.readouterr().out
    assert "| patch_state |" in out and "classic" in out and "ok" in out
