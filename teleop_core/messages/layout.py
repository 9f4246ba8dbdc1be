"""Wire layout constants: magic, type ids, struct formats and offsets (docs/protocol.md).

All integers and floats are little-endian. Every message starts with the same 64-byte
header; bytes 0..3 (magic, version, type) keep their meaning in every schema version.
"""

from __future__ import annotations

import struct
from typing import Final

__all__ = [
    "CRC",
    "CRC_SIZE",
    "HEADER",
    "HEADER_SIZE",
    "JOINT_BODY",
    "JSON_BODY",
    "MAGIC",
    "MAX_MESSAGE_BYTES",
    "PEER_BODY",
    "PEER_FLOATS",
    "PEER_POSE_SIZE",
    "TORQUE_BODY",
    "TYPE_ESTOP",
    "TYPE_ESTOP_STATE",
    "TYPE_JOINT_STATE",
    "TYPE_LOOP_STATS",
    "TYPE_PEER_POSE",
    "TYPE_SITE_CLOCK",
    "TYPE_STATUS",
    "TYPE_TELEMETRY",
    "TYPE_TORQUE_COMMAND",
]

#: Bytes 0..1 of every message: ASCII "TL".
MAGIC: Final = b"TL"

TYPE_JOINT_STATE: Final = 1
TYPE_TORQUE_COMMAND: Final = 2
TYPE_PEER_POSE: Final = 3
TYPE_STATUS: Final = 4
TYPE_LOOP_STATS: Final = 5
TYPE_SITE_CLOCK: Final = 6
TYPE_ESTOP: Final = 7
TYPE_ESTOP_STATE: Final = 8
#: A telemetry batch (services/telemetry.py): this header, then its own body (protocol.md §1).
TYPE_TELEMETRY: Final = 9

#: Header: magic, schema_version u8, type u8, sender_len u8, reserved 3 bytes (zero),
#: seq u64, tick i64, stamp_ns u64, sender_id 32 bytes (UTF-8, zero padded).
HEADER: Final = struct.Struct("<2sBBB3sQqQ32s")
HEADER_SIZE: Final = HEADER.size  # 64

#: JointState body prefix at offset 64: dof u8, flags u8, reserved 6 bytes; then
#: q[dof], qd[dof], wrench[6] as float64 from offset 72.
JOINT_BODY: Final = struct.Struct("<BB6s")
#: TorqueCommand body prefix at offset 64: dof u8, mode u8, reserved 6 bytes; then tau[dof].
TORQUE_BODY: Final = struct.Struct("<BB6s")
#: Offset of the first float of a JointState / TorqueCommand.
JOINT_FLOATS_OFFSET: Final = HEADER_SIZE + JOINT_BODY.size  # 72

#: PeerPose body prefix at offset 64: echo_seq u64, echo_stamp_ns u64, state u8,
#: command u8, reserved 6 bytes; then 20 float64 from offset 88 (the last one, energy_in_j,
#: since schema version 2).
PEER_BODY: Final = struct.Struct("<QQBB6s")
PEER_FLOATS_OFFSET: Final = HEADER_SIZE + PEER_BODY.size  # 88
PEER_FLOATS: Final = 20
PEER_POSE_SIZE: Final = PEER_FLOATS_OFFSET + 8 * PEER_FLOATS  # 248

#: Status / LoopStats / SiteClock / EStop / EStopState body at offset 64: json_len u32,
#: then json_len bytes of UTF-8 JSON.
JSON_BODY: Final = struct.Struct("<I")
JSON_OFFSET: Final = HEADER_SIZE + JSON_BODY.size  # 68

#: Trailer of every message (schema version 2): CRC-32 (zlib / IEEE 802.3, as
#: ``binascii.crc32``) of all the bytes before it, little-endian u32. The sizes and offsets
#: above are of the message without its trailer.
CRC: Final = struct.Struct("<I")
CRC_SIZE: Final = CRC.size  # 4

#: No message may be longer than this (bounds the JSON bodies).
MAX_MESSAGE_BYTES: Final = 65536

assert HEADER_SIZE == 64 and JOINT_FLOATS_OFFSET == 72 and PEER_POSE_SIZE == 248
