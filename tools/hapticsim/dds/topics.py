"""Python declarations of the DDS topic types of protocol/dds/hapticsim_topics.idl.

The type names equal the IDL's scoped names so the Python binding and the C publisher match; the field
order and types must follow the IDL exactly (tools/tests/test_dds_topics.py checks the round trip against
the C++ publisher).

The big sequences (positions, triangles, homes) are read as numpy arrays: `numeric_sequences` swaps the
binding's per-element (un)packing of those fields for one view onto the sample's bytes, so a 100k-node
positions sample costs one copy instead of 300k Python floats. The wire type stays `sequence<float>` /
`sequence<uint32>`, so the types still match the C publisher's.
"""


from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from cyclonedds.idl import IdlEnum, IdlStruct
from cyclonedds.idl._machinery import PlainCdrV2SequenceOfPrimitiveMachine
from cyclonedds.idl.annotations import key
from cyclonedds.idl.types import float32, int32, sequence, uint8, uint32, uint64

TOPIC_MESH_TOPOLOGY = "hapticsim_mesh_topology"
TOPIC_MESH_POSITIONS = "hapticsim_mesh_positions"
TOPIC_TOOL_STATE = "hapticsim_tool_state"
TOPIC_FORCE = "hapticsim_force"
TOPIC_CONTACT_EVENT = "hapticsim_contact_event"
TOPIC_CUT_EVENT = "hapticsim_cut_event"
TOPIC_DEVICE_STATUS = "hapticsim_device_status"
TOPIC_BOARD_PATCH = "hapticsim_board_patch"

LOOPBACK_CONFIG = Path(__file__).resolve().parents[3] / "host" / "dds" / "config" / "cyclonedds-loopback.xml"


@dataclass
class Vec3f(IdlStruct, typename="hapticsim::dds::Vec3f"):
    x: float32
    y: float32
    z: float32


@dataclass
class MeshTopology(IdlStruct, typename="hapticsim::dds::MeshTopology"):
    object_id: uint32
    key("object_id")
    name: str
    revision: uint32
    node_count: uint32
    triangles: sequence[uint32]
    home_xyz: sequence[float32]


@dataclass
class MeshPositions(IdlStruct, typename="hapticsim::dds::MeshPositions"):
    object_id: uint32
    key("object_id")
    revision: uint32
    sim_time_ns: uint64
    xyz: sequence[float32]


@dataclass
class ToolState(IdlStruct, typename="hapticsim::dds::ToolState"):
    tool_id: uint8
    key("tool_id")
    sim_time_ns: uint64
    point: Vec3f
    axis: Vec3f
    jaw: float32
    in_contact: bool
    contact_face: int32


@dataclass
class ForceState(IdlStruct, typename="hapticsim::dds::ForceState"):
    tool_id: uint8
    key("tool_id")
    sim_time_ns: uint64
    force: Vec3f
    normal: float32
    bar: float32


class ContactKind(IdlEnum, typename="hapticsim::dds::ContactKind"):
    CONTACT_START = 0
    CONTACT_FACE_CHANGED = 1
    CONTACT_LEAVING_PATCH = 2
    CONTACT_LOST = 3


@dataclass
class ContactEvent(IdlStruct, typename="hapticsim::dds::ContactEvent"):
    tool_id: uint8
    key("tool_id")
    sim_time_ns: uint64
    kind: ContactKind
    object_id: uint32
    face: int32
    point: Vec3f


class CutKind(IdlEnum, typename="hapticsim::dds::CutKind"):
    CUT_THRESHOLD_CROSSED = 0
    CUT_START = 1
    CUT_FACE_TRANSITION = 2
    CUT_STOP = 3


@dataclass
class CutEvent(IdlStruct, typename="hapticsim::dds::CutEvent"):
    tool_id: uint8
    key("tool_id")
    sim_time_ns: uint64
    kind: CutKind
    object_id: uint32
    face: int32
    point: Vec3f
    faces_created: uint32
    nodes_created: uint32


@dataclass
class DeviceStatus(IdlStruct, typename="hapticsim::dds::DeviceStatus"):
    device_id: uint8
    key("device_id")
    sim_time_ns: uint64
    identity: str
    state: uint8
    faults: uint32
    loop_hz: float32
    stream_hz: float32
    bus_load: float32
    link_up: bool


@dataclass
class BoardPatch(IdlStruct, typename="hapticsim::dds::BoardPatch"):
    tool_id: uint8
    key("tool_id")
    sim_time_ns: uint64
    patch_id: uint8
    object_id: uint32
    revision: uint32
    contact_face: int32
    faces: sequence[uint32]
    nodes: sequence[uint32]
    ring_nodes: sequence[uint32]


class _NumpySequence(PlainCdrV2SequenceOfPrimitiveMachine):  # type: ignore[misc]
    """A sequence of one primitive type read as a numpy view of the sample's buffer, written from an array."""

    def __init__(self, base: PlainCdrV2SequenceOfPrimitiveMachine, dtype: str) -> None:
        self.__dict__.update(base.__dict__)
        self.dtype = np.dtype(dtype)

    def serialize(self, buffer: Any, value: Any, for_key: bool = False) -> None:
        arr = np.ascontiguousarray(value, dtype=self.dtype.newbyteorder(buffer._endian))
        buffer.align(4)
        buffer.write("I", 4, arr.size)
        if arr.size:
            buffer.align(self.alignment)
            buffer.write_bytes(arr.tobytes())

    def deserialize(self, buffer: Any) -> Any:
        buffer.align(4)
        n = buffer.read("I", 4)
        if not n:
            return np.zeros(0, dtype=self.dtype)
        buffer.align(self.alignment)
        out = np.frombuffer(buffer._bytes, dtype=self.dtype.newbyteorder(buffer._endian), count=n, offset=buffer._pos)
        buffer._pos += n * self.dtype.itemsize
        return out


def numeric_sequences(typ: type[IdlStruct], fields: dict[str, str]) -> None:
    """Reads and writes the named sequence fields of `typ` as numpy arrays of the given dtypes."""
    idl = typ.__idl__
    idl.populate()
    for machine in (idl.v0_machine, idl.v2_machine):
        for name, dtype in fields.items():
            m = machine.members_machines[name]
            if not isinstance(m, _NumpySequence):
                machine.members_machines[name] = _NumpySequence(m, dtype)


numeric_sequences(MeshPositions, {"xyz": "<f4"})
numeric_sequences(MeshTopology, {"triangles": "<u4", "home_xyz": "<f4"})

# topic name -> (type, reliable/transient-local?) as the C++ publisher offers them
TOPICS: dict[str, tuple[type[IdlStruct], str]] = {
    TOPIC_MESH_TOPOLOGY: (MeshTopology, "topology"),
    TOPIC_MESH_POSITIONS: (MeshPositions, "stream"),
    TOPIC_TOOL_STATE: (ToolState, "stream"),
    TOPIC_FORCE: (ForceState, "stream"),
    TOPIC_CONTACT_EVENT: (ContactEvent, "event"),
    TOPIC_CUT_EVENT: (CutEvent, "event"),
    TOPIC_DEVICE_STATUS: (DeviceStatus, "stream"),
    TOPIC_BOARD_PATCH: (BoardPatch, "topology"),
}
