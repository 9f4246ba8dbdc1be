"""The byte layouts (docs/protocol.md §2-§4): the header, the hot-path bodies, the trailer.

All integers and floats are little-endian. Every message starts with the same 64-byte
header; bytes 0..3 (magic, version, type) keep their meaning in every schema version. The
constants below are the layout table; :func:`pack_header` and :func:`read_header` write and
check the header; the rest encodes and decodes the packed binary bodies of the hot-path
messages (JointState, TorqueCommand, PeerPose). The JSON bodies and the CRC-32 trailer are
written by :mod:`teleop_wire.codec`, which calls these.

Decoders receive an immutable ``bytes`` whose magic, version, type and header have been
checked, view the float block in place (``np.frombuffer``: read-only, no copy), check it with
the schema's own :func:`~teleop_wire.checks.check_block`, and build the model with
:func:`~teleop_wire.header.construct`.
"""

from __future__ import annotations

import struct
from typing import Final

import numpy as np

from teleop_core.safety.states import SafetyState
from teleop_wire.checks import (
    DecodeError,
    MessageValueError,
    SanityLimits,
    check_block,
    check_dof,
    check_echo,
    check_energy,
    check_unit_quaternion,
)
from teleop_wire.header import (
    MAX_SENDER_ID_BYTES,
    JointStateFlags,
    MessageBase,
    PeerCommand,
    TorqueMode,
    construct,
)
from teleop_wire.schemas import (
    F8,
    IMPEDANCE_FLOATS_PER_JOINT,
    JOINT_STATE_FLAG_BITS,
    PEER_COMMAND_BITS,
    PEER_POSE_SEGMENTS,
    JointState,
    PeerPose,
    TorqueCommand,
    joint_state_segments,
    torque_command_segments,
)

__all__ = [
    "CRC", "CRC_SIZE", "HEADER", "HEADER_SIZE", "JOINT_BODY", "JSON_BODY", "MAGIC",
    "MAX_MESSAGE_BYTES", "PEER_BODY", "PEER_FLOATS", "PEER_POSE_SIZE", "TORQUE_BODY",
    "TYPE_ESTOP", "TYPE_ESTOP_STATE", "TYPE_JOINT_STATE", "TYPE_LOOP_STATS", "TYPE_PEER_POSE",
    "TYPE_SITE_CLOCK", "TYPE_STATUS", "TYPE_TELEMETRY", "TYPE_TORQUE_COMMAND",
    "decode_joint_state", "decode_peer_pose", "decode_torque_command", "encode_joint_state",
    "encode_peer_pose", "encode_torque_command", "joint_state_model", "pack_header",
    "peer_pose_model", "read_header", "torque_command_model",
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

# --- The header ---------------------------------------------------------------------------

_ZERO_PAD = bytes(MAX_SENDER_ID_BYTES)
_NO_RESERVED = bytes(3)


def pack_header(msg: MessageBase, type_id: int) -> bytes:
    """The 64 header bytes of ``msg``; ``ValueError`` if a field cannot be represented."""
    sid = msg.sender_id.encode("utf-8")
    if len(sid) > MAX_SENDER_ID_BYTES:
        raise ValueError(f"sender_id longer than {MAX_SENDER_ID_BYTES} UTF-8 bytes")
    try:
        return HEADER.pack(
            MAGIC,
            msg.schema_version,
            type_id,
            len(sid),
            _NO_RESERVED,
            msg.seq,
            msg.tick,
            msg.stamp_ns,
            sid,
        )
    except struct.error as exc:
        raise ValueError(f"header field out of its wire range: {exc}") from None


def read_header(buf: bytes) -> dict:
    """Check the header fields after magic, version and type; return them as model fields.

    The caller has checked ``len(buf) >= HEADER_SIZE``, the magic, the version and the type.
    """
    _, version, _, slen, reserved, seq, tick, stamp_ns, sid = HEADER.unpack_from(buf)
    if reserved != _NO_RESERVED:
        raise DecodeError("undecodable", "reserved header bytes are not zero")
    if not 1 <= slen <= MAX_SENDER_ID_BYTES:
        raise DecodeError("undecodable", f"sender_id length {slen}")
    if sid[slen:] != _ZERO_PAD[slen:]:
        raise DecodeError("undecodable", "sender_id padding is not zero")
    try:
        sender_id = sid[:slen].decode("utf-8")
    except UnicodeDecodeError:
        raise DecodeError("undecodable", "sender_id is not UTF-8") from None
    if not sender_id.isprintable():
        raise DecodeError("undecodable", "sender_id is not printable")
    if seq == 0:
        raise DecodeError("out_of_range", "seq must be >= 1")
    if tick < 0:
        raise DecodeError("out_of_range", f"tick {tick} < 0")
    return {
        "schema_version": version,
        "sender_id": sender_id,
        "seq": seq,
        "tick": tick,
        "stamp_ns": stamp_ns,
    }


# --- The hot-path bodies ------------------------------------------------------------------

_RESERVED6 = bytes(6)
_STATES = {int(s): s for s in SafetyState}
_MODES = {int(m): m for m in TorqueMode}
_JS_FLAGS = {i: JointStateFlags(i) for i in range(JOINT_STATE_FLAG_BITS + 1)}
_COMMANDS = {i: PeerCommand(i) for i in range(PEER_COMMAND_BITS + 1)}



def _vector(name: str, value: object, length: int | None = None) -> np.ndarray:
    arr = np.asarray(value, dtype=F8)
    if arr.ndim != 1 or (length is not None and arr.shape[0] != length):
        raise ValueError(f"{name}: cannot encode shape {arr.shape}")
    return arr


def _floats(buf: bytes, offset: int, count: int) -> np.ndarray:
    if len(buf) != offset + 8 * count:
        raise DecodeError("undecodable", f"length {len(buf)}, expected {offset + 8 * count}")
    return np.frombuffer(buf, dtype=F8, count=count, offset=offset)


def _body_prefix(buf: bytes, fmt: struct.Struct, name: str) -> tuple:
    if len(buf) < JOINT_FLOATS_OFFSET:
        raise DecodeError("undecodable", f"{name}: truncated before the body")
    *values, reserved = fmt.unpack_from(buf, 64)
    if reserved != _RESERVED6:
        raise DecodeError("undecodable", f"{name}: reserved body bytes are not zero")
    return tuple(values)


def encode_joint_state(msg: JointState) -> bytes:
    q = _vector("q", msg.q)
    dof = q.shape[0]
    qd = _vector("qd", msg.qd, dof)
    wrench = _vector("wrench", msg.wrench, 6)
    if not 0 <= dof <= 255:
        raise ValueError(f"q: cannot encode {dof} joints")
    body = JOINT_BODY.pack(dof, int(msg.flags), _RESERVED6)
    return b"".join(
        (pack_header(msg, TYPE_JOINT_STATE), body, q.tobytes(), qd.tobytes(), wrench.tobytes())
    )


def decode_joint_state(buf: bytes, header: dict, limits: SanityLimits) -> JointState:
    dof, flags = _body_prefix(buf, JOINT_BODY, "JointState")
    check_dof("q", dof)
    block = _floats(buf, JOINT_FLOATS_OFFSET, 2 * dof + 6)
    if flags not in _JS_FLAGS:
        raise MessageValueError("out_of_range", f"flags: undefined bits in {flags:#x}")
    check_block(block, limits.joint_state_bounds(dof), joint_state_segments(dof))
    return joint_state_model(buf, header)


def joint_state_model(buf: bytes, header: dict) -> JointState:
    """The model of JointState bytes that passed every check (``header``: read_header's)."""
    dof = buf[64]
    block = np.frombuffer(buf, dtype=F8, count=2 * dof + 6, offset=JOINT_FLOATS_OFFSET)
    header["q"] = block[:dof]
    header["qd"] = block[dof : 2 * dof]
    header["wrench"] = block[2 * dof :]
    header["flags"] = _JS_FLAGS[buf[65]]
    return construct(JointState, header)


def encode_torque_command(msg: TorqueCommand) -> bytes:
    tau = _vector("tau", msg.tau)
    dof = tau.shape[0]
    if not 0 <= dof <= 255:
        raise ValueError(f"tau: cannot encode {dof} joints")
    body = TORQUE_BODY.pack(dof, int(msg.mode), _RESERVED6)
    parts = [pack_header(msg, TYPE_TORQUE_COMMAND), body, tau.tobytes()]
    if msg.impedance is not None:
        parts.append(_vector("impedance", msg.impedance, IMPEDANCE_FLOATS_PER_JOINT * dof)
                     .tobytes())
    return b"".join(parts)


def decode_torque_command(buf: bytes, header: dict, limits: SanityLimits) -> TorqueCommand:
    dof, mode = _body_prefix(buf, TORQUE_BODY, "TorqueCommand")
    check_dof("tau", dof)
    held = mode == TorqueMode.IMPEDANCE
    count = dof * (1 + IMPEDANCE_FLOATS_PER_JOINT) if held else dof
    block = _floats(buf, JOINT_FLOATS_OFFSET, count)
    if mode not in _MODES:
        raise MessageValueError("out_of_range", f"mode: undefined value {mode}")
    check_block(block, limits.torque_command_bounds(dof, held),
                torque_command_segments(dof, held))
    return torque_command_model(buf, header)


def torque_command_model(buf: bytes, header: dict) -> TorqueCommand:
    """The model of TorqueCommand bytes that passed every check."""
    dof, mode = buf[64], buf[65]
    held = mode == TorqueMode.IMPEDANCE
    count = dof * (1 + IMPEDANCE_FLOATS_PER_JOINT) if held else dof
    block = np.frombuffer(buf, dtype=F8, count=count, offset=JOINT_FLOATS_OFFSET)
    header["tau"] = block[:dof]
    header["mode"] = _MODES[mode]
    header["impedance"] = block[dof:] if held else None
    return construct(TorqueCommand, header)


def encode_peer_pose(msg: PeerPose) -> bytes:
    state, command = int(msg.state), int(msg.command)
    body = PEER_BODY.pack(msg.echo_seq, msg.echo_stamp_ns, state, command, _RESERVED6)
    return b"".join(
        (
            pack_header(msg, TYPE_PEER_POSE),
            body,
            _vector("position_m", msg.position_m, 3).tobytes(),
            _vector("eps", msg.eps, 4).tobytes(),
            _vector("linear_velocity_m_per_s", msg.linear_velocity_m_per_s, 3).tobytes(),
            _vector("angular_velocity_rad_per_s", msg.angular_velocity_rad_per_s, 3).tobytes(),
            _vector("wrench", msg.wrench, 6).tobytes(),
            _vector("energy_in_j", (msg.energy_in_j,), 1).tobytes(),
        )
    )


def decode_peer_pose(buf: bytes, header: dict, limits: SanityLimits) -> PeerPose:
    if len(buf) != PEER_POSE_SIZE:
        raise DecodeError("undecodable", f"PeerPose length {len(buf)}, expected {PEER_POSE_SIZE}")
    echo_seq, echo_stamp_ns, state, command, reserved = PEER_BODY.unpack_from(buf, 64)
    if reserved != _RESERVED6:
        raise DecodeError("undecodable", "PeerPose: reserved body bytes are not zero")
    if state not in _STATES:
        raise MessageValueError("out_of_range", f"state: undefined value {state}")
    if command not in _COMMANDS:
        raise MessageValueError("out_of_range", f"command: undefined bits in {command:#x}")
    block = np.frombuffer(buf, dtype=F8, count=PEER_FLOATS, offset=PEER_FLOATS_OFFSET)
    check_block(block, limits.peer_pose_bounds(), PEER_POSE_SEGMENTS)
    eps = block[3:7]
    check_unit_quaternion("eps", eps, limits.unit_quaternion_tolerance)
    check_echo(echo_seq, echo_stamp_ns)
    check_energy(float(block[19]))
    return peer_pose_model(buf, header)


def peer_pose_model(buf: bytes, header: dict) -> PeerPose:
    """The model of PeerPose bytes that passed every check."""
    echo_seq, echo_stamp_ns, state, command, _ = PEER_BODY.unpack_from(buf, 64)
    block = np.frombuffer(buf, dtype=F8, count=PEER_FLOATS, offset=PEER_FLOATS_OFFSET)
    header["position_m"] = block[0:3]
    header["eps"] = block[3:7]
    header["linear_velocity_m_per_s"] = block[7:10]
    header["angular_velocity_rad_per_s"] = block[10:13]
    header["wrench"] = block[13:19]
    header["energy_in_j"] = float(block[19])
    header["echo_seq"] = echo_seq
    header["echo_stamp_ns"] = echo_stamp_ns
    header["state"] = _STATES[state]
    header["command"] = _COMMANDS[command]
    return construct(PeerPose, header)
