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


def _load(table: str = "vector") -> list[dict[str, Any]]:
    with VECTORS.open("rb") as f:
        return list(tomllib.load(f)[table])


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


@pytest.mark.parametrize("v", _load("reject"), ids=lambda v: v["name"])
def test_reject_vector_is_refused_naming_its_field(v: dict[str, Any]) -> None:
    frames = _frames(v)
    r = p.Reassembler(v["profile"])
    for can_id, data in frames[:-1]:
        assert r.feed(can_id, data, 0.0) is None
    with pytest.raises(p.CodecError) as e:
        r.feed(*frames[-1], 0.0)
    assert (e.value.kind, e.value.where) == (v["error"], v["field"])


def test_reject_vectors_cover_the_node_streams_out_of_spec() -> None:
    vs = _load("reject")
    assert {v["error"] for v in vs} == {"out_of_range"}
    for message in ("ring_update", "patch_state"):
        fields = {v["field"] for v in vs if v["message"] == message}
        assert f"{message}.scale" in fields  # a shift beyond 12 or a reserved bit
        assert any(".d[" in f for f in fields)  # the reserved -128 delta
        assert f"{message}.first_node" in fields  # beyond the capacity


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
