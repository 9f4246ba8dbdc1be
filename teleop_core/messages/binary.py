"""Packed binary bodies of the hot-path messages (docs/protocol.md, "Hot-path messages").

Decoders receive an immutable ``bytes`` whose magic, version, type and header have been
checked, view the float block in place (``np.frombuffer``: read-only, no copy), check it with
the schema's own :func:`~teleop_core.messages.checks.check_block`, and build the model with
:func:`~teleop_core.messages.wire_header.construct`.
"""

from __future__ import annotations

import numpy as np

from teleop_core.messages.checks import check_block, check_dof, check_unit_quaternion
from teleop_core.messages.errors import DecodeError, MessageValueError
from teleop_core.messages.fields import F8
from teleop_core.messages.layout import (
    JOINT_BODY,
    JOINT_FLOATS_OFFSET,
    PEER_BODY,
    PEER_FLOATS,
    PEER_FLOATS_OFFSET,
    PEER_POSE_SIZE,
    TORQUE_BODY,
    TYPE_JOINT_STATE,
    TYPE_PEER_POSE,
    TYPE_TORQUE_COMMAND,
)
from teleop_core.messages.limits import SanityLimits
from teleop_core.messages.safety_state import SafetyState
from teleop_core.messages.schemas import (
    IMPEDANCE_FLOATS_PER_JOINT,
    JOINT_STATE_FLAG_BITS,
    PEER_COMMAND_BITS,
    PEER_POSE_SEGMENTS,
    JointState,
    PeerPose,
    TorqueCommand,
    check_echo,
    check_energy,
    joint_state_segments,
    torque_command_segments,
)
from teleop_core.messages.wire_enums import JointStateFlags, PeerCommand, TorqueMode
from teleop_core.messages.wire_header import construct, pack_header

__all__ = [
    "decode_joint_state",
    "decode_peer_pose",
    "decode_torque_command",
    "encode_joint_state",
    "encode_peer_pose",
    "encode_torque_command",
]

_RESERVED6 = bytes(6)
_STATES = {int(s): s for s in SafetyState}
_MODES = {int(m): m for m in TorqueMode}
_JS_FLAGS = {i: JointStateFlags(i) for i in range(JOINT_STATE_FLAG_BITS + 1)}
_COMMANDS = {i: PeerCommand(i) for i in range(PEER_COMMAND_BITS + 1)}


def _vector(name: str, value, length: int | None = None) -> np.ndarray:
    arr = np.asarray(value, dtype=F8)
    if arr.ndim != 1 or (length is not None and arr.shape[0] != length):
        raise ValueError(f"{name}: cannot encode shape {arr.shape}")
    return arr


def _floats(buf: bytes, offset: int, count: int) -> np.ndarray:
    if len(buf) != offset + 8 * count:
        raise DecodeError("undecodable", f"length {len(buf)}, expected {offset + 8 * count}")
    return np.frombuffer(buf, dtype=F8, count=count, offset=offset)


def _body_prefix(buf: bytes, fmt, name: str) -> tuple:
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
    flag_value = _JS_FLAGS.get(flags)
    if flag_value is None:
        raise MessageValueError("out_of_range", f"flags: undefined bits in {flags:#x}")
    check_block(block, limits.joint_state_bounds(dof), joint_state_segments(dof))
    header["q"] = block[:dof]
    header["qd"] = block[dof : 2 * dof]
    header["wrench"] = block[2 * dof :]
    header["flags"] = flag_value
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
    mode_value = _MODES.get(mode)
    if mode_value is None:
        raise MessageValueError("out_of_range", f"mode: undefined value {mode}")
    check_block(block, limits.torque_command_bounds(dof, held),
                torque_command_segments(dof, held))
    header["tau"] = block[:dof]
    header["mode"] = mode_value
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
    state_value = _STATES.get(state)
    if state_value is None:
        raise MessageValueError("out_of_range", f"state: undefined value {state}")
    command_value = _COMMANDS.get(command)
    if command_value is None:
        raise MessageValueError("out_of_range", f"command: undefined bits in {command:#x}")
    block = np.frombuffer(buf, dtype=F8, count=PEER_FLOATS, offset=PEER_FLOATS_OFFSET)
    check_block(block, limits.peer_pose_bounds(), PEER_POSE_SEGMENTS)
    eps = block[3:7]
    check_unit_quaternion("eps", eps, limits.unit_quaternion_tolerance)
    check_echo(echo_seq, echo_stamp_ns)
    energy = float(block[19])
    check_energy(energy)
    header["position_m"] = block[0:3]
    header["eps"] = eps
    header["linear_velocity_m_per_s"] = block[7:10]
    header["angular_velocity_rad_per_s"] = block[10:13]
    header["wrench"] = block[13:19]
    header["energy_in_j"] = energy
    header["echo_seq"] = echo_seq
    header["echo_stamp_ns"] = echo_stamp_ns
    header["state"] = state_value
    header["command"] = command_value
    return construct(PeerPose, header)
