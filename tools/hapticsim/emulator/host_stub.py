"""A minimal host for the emulator's tests, benchmarks and self-contained demos.

It is NOT the host simulator (host/ is): it does the handshake, keeps the host heartbeat going, writes
registers, downloads a patch and sends ring updates, and collects what the board sends, over any
python-can Bus. The patch conversion (`patch_to_message`) is the inverse of Device.patch_from_message.
"""
from __future__ import annotations

from collections import defaultdict
from typing import Any

import can
import numpy as np
import numpy.typing as npt

from hapticsim import protocol as P
from hapticsim.protocol import node_stream

from .patch import Patch
from .registers import f32_bits


def patch_to_message(patch: Patch, origin: npt.ArrayLike = (0.0, 0.0, 0.0),
                     features: int = int(P.FeatureBits.STICKY_NODE)) -> P.PatchDownload:
    """Loop patch (positions relative to `origin`) -> patch_download. Non-ring nodes become board nodes
    (in order), ring nodes the ring entries; each board node carries its home spring ([0044])."""
    board = np.flatnonzero(~patch.ring)
    ring = np.flatnonzero(patch.ring)
    index = np.full(patch.node_count, -1, dtype=np.int64)
    index[board] = np.arange(len(board))
    index[ring] = len(board) + np.arange(len(ring))
    ids = patch.node_id_array()
    face_ids = patch.face_ids if patch.face_ids.size else np.arange(len(patch.faces), dtype=np.int64)
    nodes = [P.PatchNode(pos=tuple(map(float, patch.positions[i])), home=tuple(map(float, patch.homes[i])),
                         mass=float(patch.masses[i]), home_k_s=float(patch.home_ks[i]),
                         home_k_d=float(patch.home_kd[i]), id=int(ids[i])) for i in board]
    springs = []
    for k, (a, b) in enumerate(patch.springs):
        ia, ib = int(index[a]), int(index[b])
        if patch.ring[a] and patch.ring[b]:
            continue  # both ends fixed: no force on any simulated node
        if patch.ring[a]:
            ia, ib = ib, ia
        springs.append(P.PatchSpring(a=ia, b=ib, k_s=float(patch.spring_ks[k]), k_d=float(patch.spring_kd[k]),
                                     rest=float(patch.spring_rest[k])))
    faces = [P.PatchFace(n=tuple(int(index[v]) for v in f), id=int(face_ids[k])) for k, f in enumerate(patch.faces)]
    ring_nodes = [P.RingNode(node=int(i) & 0xFF, pos=tuple(map(float, patch.positions[i]))) for i in ring]
    feats = P.FeatureBits(features)
    if patch.cut_threshold > 0:
        feats |= P.FeatureBits.CUTTING
    kw: dict[str, Any] = {}
    if feats & P.FeatureBits.CUTTING:
        kw["cut_threshold"] = float(patch.cut_threshold)
        kw["cut_hysteresis"] = int(round(100.0 * (1.0 - patch.cut_release)))
        kw["cut_give"] = int(round(100.0 * (1.0 - patch.cut_keep)))
    if feats & P.FeatureBits.FRICTION:
        kw["friction"] = float(patch.friction[0]) if patch.friction.size else 0.0
    return P.PatchDownload(patch_id=patch.patch_id & 0xFF, features=feats, material=P.MaterialFlags(0),
                           origin=tuple(map(float, origin)), contact_face=int(patch.contact_face),
                           spring_power=float(patch.spring_power), return_scale=float(patch.return_scale),
                           nodes=nodes, springs=springs, faces=faces, ring=ring_nodes, **kw)


class HostStub:
    def __init__(self, bus: can.BusABC, profile: str = "fd") -> None:
        self.bus = bus
        self.profile = profile
        self.fd = profile == "fd"
        self.sender = P.Sender(profile)
        self.reassembler = P.Reassembler(profile)
        self.received: dict[type, list[Any]] = defaultdict(list)
        self.errors: list[str] = []
        self.hb_seq = 0
        self.reg_seq = 0
        self.cmd_seq = 0

    def send(self, msg: Any) -> None:
        for can_id, data in self.sender.encode(msg):
            self.send_raw(can_id, data)

    def send_raw(self, can_id: int, data: bytes) -> None:
        self.bus.send(can.Message(arbitration_id=can_id, data=data, is_extended_id=False, is_fd=self.fd,
                                  bitrate_switch=self.fd))

    def poll(self, timeout: float = 0.0) -> int:
        n = 0
        while True:
            m = self.bus.recv(timeout=timeout if n == 0 else 0.0)
            if m is None:
                return n
            n += 1
            cls = P.MESSAGES.get(m.arbitration_id)
            if cls is not None and cls.DIR != "b2h":
                continue
            try:
                msg = self.reassembler.feed(m.arbitration_id, bytes(m.data), float(m.timestamp or 0.0))
            except P.CodecError as e:
                self.errors.append(f"0x{m.arbitration_id:03X} {bytes(m.data).hex()}: {e}")
                continue
            if msg is not None:
                self.received[type(msg)].append(msg)

    def last(self, cls: type) -> Any:
        lst = self.received.get(cls)
        return lst[-1] if lst else None

    def take(self, cls: type) -> list[Any]:
        return self.received.pop(cls, [])

    # ---- host actions ------------------------------------------------------------------------------
    def heartbeat(self, state: P.HostState = P.HostState.RUNNING) -> None:
        self.send(P.HeartbeatHost(state=state, seq=self.hb_seq & 0xFF))
        self.hb_seq += 1

    def identity_request(self) -> None:
        self.send(P.IdentityRequest(version_major=P.PROTOCOL_VERSION[0], version_minor=P.PROTOCOL_VERSION[1]))

    def write_register(self, reg: P.Register, value: float | int) -> int:
        rtype = P.REGISTERS[int(reg)][1]
        raw = f32_bits(float(value)) if rtype == "f32" else int(value)
        self.reg_seq = (self.reg_seq + 1) & 0xFF
        self.send(P.RegisterWrite(reg=reg, seq=self.reg_seq, value=raw))
        return self.reg_seq

    def read_register(self, reg: P.Register) -> int:
        self.reg_seq = (self.reg_seq + 1) & 0xFF
        self.send(P.RegisterRead(reg=reg, seq=self.reg_seq))
        return self.reg_seq

    def command(self, op: int, arg: int = 0) -> int:
        """Sends command {op, seq, arg} (op: a CommandOp, or any u8 to test unknown ops); returns the seq."""
        self.cmd_seq = (self.cmd_seq + 1) & 0xFF
        self.send(P.Command(op=int(op), seq=self.cmd_seq, arg=int(arg)))
        return self.cmd_seq

    def download(self, patch: Patch, origin: npt.ArrayLike = (0.0, 0.0, 0.0),
                 features: int = int(P.FeatureBits.STICKY_NODE)) -> None:
        self.send(patch_to_message(patch, origin, features))

    def ring_update(self, patch_id: int, displacements: npt.ArrayLike, seq: int = 0, first: int = 0) -> None:
        d = np.asarray(displacements, dtype=np.float64).reshape(-1, 3)
        per = P.CAPACITIES["stream_nodes"]
        for start in range(0, len(d), per):
            scale, nodes = node_stream.pack(d[start:start + per].tolist())
            self.send(P.RingUpdate(patch_id=patch_id & 0xFF, seq=seq & 0xFF, first_node=first + start,
                                   scale=scale, nodes=nodes))
