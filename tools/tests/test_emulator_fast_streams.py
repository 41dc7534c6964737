"""The emulator's fast stream encoders produce exactly the generated codec's bytes."""
from __future__ import annotations

import numpy as np
import pytest

from hapticsim import protocol as P
from hapticsim.emulator.device import pack_delta_array, pack_deltas
from hapticsim.emulator.fast_streams import force_report_frame, patch_state_frame, tool_state_frame
from hapticsim.protocol import node_stream


@pytest.mark.parametrize("seed", range(40))
def test_tool_state_bytes_equal_the_codec(seed: int) -> None:
    rng = np.random.default_rng(seed)
    scale = 10 ** rng.uniform(-4, 0)  # up to 1 m: beyond the +-0.327 m range, so saturation is exercised
    point = rng.normal(size=3) * scale
    if seed % 9 == 0:
        point[1] = np.nan
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    flags = int(rng.integers(0, 0x3F))
    tick = int(rng.integers(0, 2**32))
    fast = tool_state_frame(0, flags, tick, point, axis)
    msg = P.ToolState(tool=0, flags=P.ToolFlags(flags), tick=tick, point=tuple(point), axis=tuple(axis), jaw=0.0)
    [(can_id, data)] = P.encode(msg, "fd")
    assert (fast.can_id, fast.data) == (can_id, data)


@pytest.mark.parametrize("seed", range(40))
def test_patch_state_bytes_equal_the_codec(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    k = int(rng.integers(1, P.CAPACITIES["stream_nodes"] + 1))
    d = rng.normal(size=(k, 3)) * 10 ** rng.uniform(-6, -0.5)
    if seed % 7 == 0:
        d[0, 2] = np.nan
    assert pack_deltas(d) == node_stream.pack(d.tolist())
    scale, q = pack_delta_array(d)
    fast = patch_state_frame(3, 300 + seed, 70000 + seed, 5, scale, q)
    msg = P.PatchState(patch_id=3, seq=(300 + seed) & 0xFF, tick=(70000 + seed) & 0xFFFF, first_node=5,
                       scale=scale, nodes=pack_deltas(d)[1])
    [(can_id, data)] = P.encode(msg, "fd")
    assert (fast.can_id, fast.data) == (can_id, data)


@pytest.mark.parametrize("point", [(np.inf, 0.0, 0.0), (-np.inf, 1e-3, 0.0), (0.327675, -0.327685, 0.5e-5),
                                   (-0.5e-5, 1.5e-5, -2.5e-5)])
def test_tool_state_edge_values_equal_the_codec(point: tuple[float, float, float]) -> None:
    fast = tool_state_frame(0, 0, 1, point, (0.0, 0.0, 1.0))
    [(_, data)] = P.encode(P.ToolState(tool=0, flags=P.ToolFlags(0), tick=1, point=point, axis=(0.0, 0.0, 1.0)),
                           "fd")
    assert fast.data == data


@pytest.mark.parametrize("seed", range(30))
def test_force_report_bytes_equal_the_codec(seed: int) -> None:
    rng = np.random.default_rng(500 + seed)
    force = (rng.normal(size=3) * 10 ** rng.uniform(-3, 2)).astype(np.float32)  # up to 100 N: saturates +-32.8
    if seed % 11 == 0:
        force[2] = np.nan
    normal = float(rng.normal() * 10 ** rng.uniform(-3, 2))
    requested = rng.normal(size=3) * 10 ** rng.uniform(-3, 2)
    requested_normal = float(rng.normal() * 10 ** rng.uniform(-3, 2))
    flags = int(rng.integers(0, 0x3F))
    tick = int(rng.integers(0, 2**32))
    fast = force_report_frame(0, flags, tick, force, normal, requested, requested_normal)
    msg = P.ForceReport(tool=0, flags=P.ToolFlags(flags), tick=tick & 0xFFFF, force=tuple(float(v) for v in force),
                        normal=normal, requested=tuple(float(v) for v in requested), requested_normal=requested_normal)
    [(can_id, data)] = P.encode(msg, "fd")
    assert (fast.can_id, fast.data) == (can_id, data)
