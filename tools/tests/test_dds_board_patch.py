"""The host publishes the patch it downloads to the board (hapticsim_board_patch): a real host and emulator
press run, recorded over DDS, carries every download's patch as mesh indices that name the face under the
tool, the board's nodes and the ring, as the viewer draws them."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from test_app_e2e import HOST, record_press, vbus  # noqa: F401
from hapticsim.vbus.server_process import VbusServer

pytestmark = pytest.mark.skipif(HOST is None, reason="host not built (cmake --build --preset host)")


def test_the_host_publishes_the_downloaded_patch(vbus: VbusServer, tmp_path: Path) -> None:
    from hapticsim.dds.record_format import read_records

    rec_file = record_press(vbus, tmp_path)
    topology: dict[int, dict] = {}
    patches: list[dict] = []
    faces_in_contact: set[int] = set()
    for topic, _wall, s in read_records(rec_file):
        if topic == "hapticsim_mesh_topology":
            topology[int(s["revision"])] = s
        elif topic == "hapticsim_board_patch":
            patches.append(s)
        elif topic == "hapticsim_tool_state" and s["tool_id"] == 0 and s["in_contact"]:
            faces_in_contact.add(int(s["contact_face"]))
    assert patches, "no board patch published during a press"
    for p in patches:
        topo = topology[p["revision"]]
        tri = np.asarray(topo["triangles"]).reshape(-1, 3)
        nodes, ring, faces = set(p["nodes"]), set(p["ring_nodes"]), list(p["faces"])
        assert p["tool_id"] == 0 and p["patch_id"] > 0 and p["object_id"] == 0
        assert 3 <= len(nodes) == len(p["nodes"]) <= 32 and 0 < len(ring) == len(p["ring_nodes"]) <= 32
        assert not nodes & ring, "a ring node is not a board node"
        assert p["contact_face"] in faces and max(faces) < len(tri)
        assert set(tri[p["contact_face"]].tolist()) <= nodes  # the board simulates its contact face
        assert set(tri[faces].ravel().tolist()) <= nodes | ring
    # The face the tool touched is a face of a patch the board had.
    assert faces_in_contact and faces_in_contact <= {f for p in patches for f in p["faces"]}
