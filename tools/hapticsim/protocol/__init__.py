"""The haptic simulator CAN protocol in Python: generated message dataclasses (from protocol/spec/messages.yaml),
encode() to frames, a Reassembler for multi-frame transfers, CodecError, node-stream and bus-load helpers.

    from hapticsim import protocol as p
    frames = p.encode(p.ToolState(tool=0, point=(0.01, 0.02, 0.0)))
    msg = p.Reassembler("fd").feed(*frames[0], timestamp=0.0)
"""

from hapticsim.protocol._spec import *  # noqa: F401,F403 (the generated message set is the public API)
from hapticsim.protocol._spec import CAPACITIES, MESSAGES, MESSAGES_BY_NAME, PROFILES, PROTOCOL_VERSION, REGISTERS
from hapticsim.protocol.codec import decode_payload, encode_payload
from hapticsim.protocol.crc import crc16
from hapticsim.protocol.transport import Reassembler, Sender, decode_frame, encode, is_multi_frame, segment
from hapticsim.protocol.wire import CodecError

__all__ = [
    "CAPACITIES", "MESSAGES", "MESSAGES_BY_NAME", "PROFILES", "PROTOCOL_VERSION", "REGISTERS",
    "CodecError", "Reassembler", "Sender", "crc16", "decode_frame", "decode_payload", "encode", "encode_payload",
    "is_multi_frame", "segment",
]
