"""The shared test vectors (protocol/vectors/vectors.toml), checked in both directions with the Python codec; the
C++ codec checks the same file in protocol/tests/test_vectors.cpp."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

import pytest

from hapticsim import protocol as p
from hapticsim.protocol.flat import flatten, unflatten

VECTORS = Path(__file__).resolve().parents[2] / "protocol" / "vectors" / "vectors.toml"


def _load() -> list[dict[str, Any]]:
    with VECTORS.open("rb") as f:
        return list(tomllib.load(f)["vector"])


def _frames(v: dict[str, Any]) -> list[tuple[int, bytes]]:
    out = []
    for s in v["frames"]:
        can_id, hexdata = s.split("#")
        out.append((int(can_id, 16), bytes.fromhex(hexdata)))
    return out


@pytest.mark.parametrize("v", _load(), ids=lambda v: v["name"])
def test_vector_encodes_and_decodes(v: dict[str, Any]) -> None:
    cls = p.MESSAGES_BY_NAME[v["message"]]
    msg = unflatten(cls, v["fields"])
    frames = _frames(v)
    assert p.encode(msg, v["profile"], v["transfer_id"]) == frames
    r = p.Reassembler(v["profile"])
    out = [r.feed(can_id, data, 0.0) for can_id, data in frames]
    assert all(o is None for o in out[:-1])
    assert flatten(out[-1]) == pytest.approx(v["fields"])


def test_vectors_cover_every_message_and_both_profiles() -> None:
    vs = _load()
    assert {v["message"] for v in vs} == set(p.MESSAGES_BY_NAME)
    assert {v["profile"] for v in vs} == {"fd", "classic"}
    assert any(len(v["frames"]) > 10 for v in vs)  # a real multi-frame transfer


def test_vector_file_is_fresh() -> None:
    import importlib.util

    spec = importlib.util.spec_from_file_location("make_vectors", VECTORS.parent / "make_vectors.py")
    assert spec and spec.loader
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.render() == VECTORS.read_text(encoding="utf-8"), "run protocol/vectors/make_vectors.py"
