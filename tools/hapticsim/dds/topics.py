"""Python declarations of the DDS topic types of protocol/dds/hapticsim_topics.idl.

The type names equal the IDL's scoped names so the Python binding and the C publisher match; the field
order and types must follow the IDL exactly (tools/tests/test_dds_topics.py checks the round trip against
the C++ publisher).
"""


from dataclasses import dataclass
from pathlib import Path

from cyclonedds.idl import IdlEnum, IdlStruct
from cyclonedds.idl.annotations import key
from cyclonedds.idl.types import float32, int32, sequence, uint8, uint32, uint64

TOPIC_MESH_TOPOLOGY = "hapticsim_mesh_topology"
TOPIC_MESH_POSITIONS = "hapticsim_mesh_positions"
TOPIC_TOOL_STATE = "hapticsim_tool_state"
TOPIC_FORCE = "hapticsim_force"
TOPIC_CONTACT_EVENT = "hapticsim_contact_event"
TOPIC_CUT_EVENT = "hapticsim_cut_event"
TOPIC_DEVICE_STATUS = "hapticsim_device_status"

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


# topic name -> (type, reliable/transient-local?) as the C++ publisher offers them
TOPICS: dict[str, tuple[type[IdlStruct], str]] = {
    TOPIC_MESH_TOPOLOGY: (MeshTopology, "topology"),
    TOPIC_MESH_POSITIONS: (MeshPositions, "stream"),
    TOPIC_TOOL_STATE: (ToolState, "stream"),
    TOPIC_FORCE: (ForceState, "stream"),
    TOPIC_CONTACT_EVENT: (ContactEvent, "event"),
    TOPIC_CUT_EVENT: (CutEvent, "event"),
    TOPIC_DEVICE_STATUS: (DeviceStatus, "stream"),
}
