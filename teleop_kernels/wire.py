"""The hot messages' decode checks, compiled: the twin of :func:`teleop_wire.decode` for a
JointState, TorqueCommand or PeerPose from a known sender.

:func:`hot_check` runs every check of docs/protocol.md §2-§4 that ``decode`` runs on these
three messages (length, magic, version, type, CRC-32 trailer, header fields, body prefix,
enum values, finiteness and sanity bounds of the float block, the unit quaternion, the
echo and the energy of a pose) in one compiled pass over the bytes, plus one more: the
sender id is exactly the one expected. It answers ``OK`` only for bytes that ``decode``
accepts; anything else (a malformed message, another sender, another schema version, a
seq or stamp beyond 2⁶³) is ``SLOW``: the caller then runs ``decode`` itself, which gives
the reason (tests/core/test_wire_kernel.py checks the two against each other on valid and
corrupted messages). The arithmetic is the Python checks' own (no fastmath), so a value on a
bound is judged the same.

:class:`HotDecoder` is what a receiver calls (``teleop_wire.receive(..., hot=)``): the
model of the bytes when :func:`hot_check` says ``OK`` (built by the decoder's own last step,
so the two give equal messages), else ``None``.

``expect`` is :func:`sender_pattern`'s 36 bytes: header bytes 4..7 (sender length and the
reserved zeros) then 32..63 (the padded sender id). ``limits`` is :func:`limit_vector` of a
:class:`~teleop_wire.SanityLimits`.
"""

from __future__ import annotations

import zlib

import numpy as np
from numba import njit

from teleop_core.safety.states import SafetyState
from teleop_kernels.kinematics import JIT
from teleop_wire.binary import (
    CRC_SIZE,
    HEADER_SIZE,
    JOINT_FLOATS_OFFSET,
    PEER_FLOATS,
    PEER_FLOATS_OFFSET,
    PEER_POSE_SIZE,
    TYPE_JOINT_STATE,
    TYPE_PEER_POSE,
    TYPE_TORQUE_COMMAND,
    joint_state_model,
    peer_pose_model,
    torque_command_model,
)
from teleop_wire.checks import DEFAULT_LIMITS, MAX_DOF, SanityLimits
from teleop_wire.header import MAX_SENDER_ID_BYTES, SCHEMA_VERSION, MessageBase, TorqueMode
from teleop_wire.schemas import (
    IMPEDANCE_FLOATS_PER_JOINT,
    JOINT_STATE_FLAG_BITS,
    PEER_COMMAND_BITS,
    JointState,
    PeerPose,
    TorqueCommand,
)

__all__ = ["OK", "SLOW", "HotDecoder", "hot_check", "limit_vector", "sender_pattern",
           "warm_up"]

#: :func:`hot_check`'s verdicts.
OK, SLOW = 0, 1

_MAGIC0, _MAGIC1 = ord("T"), ord("L")
_MODE_MAX = max(int(m) for m in TorqueMode)
_IMPEDANCE = int(TorqueMode.IMPEDANCE)
_STATE_MAX = max(int(s) for s in SafetyState)
assert sorted(int(s) for s in SafetyState) == list(range(_STATE_MAX + 1))
assert sorted(int(m) for m in TorqueMode) == list(range(1, _MODE_MAX + 1))

# limit_vector's entries
(_Q, _QD, _TAU, _FORCE, _TORQUE, _POS, _VEL, _OMEGA, _ENERGY, _IMP, _UNIT) = range(11)


def limit_vector(limits: SanityLimits) -> np.ndarray:
    """The bounds :func:`hot_check` reads, in its order."""
    return np.array([limits.joint_position_rad, limits.joint_velocity_rad_per_s,
                     limits.joint_torque_n_m, limits.force_n, limits.torque_n_m,
                     limits.position_m, limits.linear_velocity_m_per_s,
                     limits.angular_velocity_rad_per_s, limits.energy_j,
                     limits.impedance_factor, limits.unit_quaternion_tolerance])


def sender_pattern(sender_id: str) -> np.ndarray | None:
    """The 36 header bytes a message of ``sender_id`` carries at 4..7 and 32..63, or
    ``None`` when no message can carry it (then every message takes the slow path)."""
    sid = sender_id.encode("utf-8")
    if not 1 <= len(sid) <= MAX_SENDER_ID_BYTES or not sender_id.isprintable():
        return None
    out = np.zeros(36, dtype=np.uint8)
    out[0] = len(sid)
    out[4:4 + len(sid)] = np.frombuffer(sid, dtype=np.uint8)
    return out


#: zlib's CRC-32 of a message *with* its trailer, when the trailer is the CRC-32 of the
#: bytes before it (CRC-32's residue: the check costs one ``zlib.crc32`` of the whole buffer).
CRC_RESIDUE = 0x2144DF1C


@njit(**JIT)
def _i63(buf, at):
    """The little-endian u64 at ``at`` if below 2⁶³, else −1."""
    if buf[at + 7] >= 0x80:
        return -1
    value = 0
    for i in range(7, -1, -1):
        value = (value << 8) | np.int64(buf[at + i])
    return value


@njit(**JIT)
def _zero(buf, start, stop):
    for i in range(start, stop):
        if buf[i] != 0:
            return False
    return True


@njit(**JIT)
def _within(block, start, stop, bound):
    """Every value of ``block[start:stop]`` finite and ``|value| <= bound`` (check_block)."""
    for i in range(start, stop):
        if not abs(block[i]) <= bound:
            return False
    return True


@njit(**JIT)
def _joint_state(buf, n, limits):
    dof = np.int64(buf[64])
    if not 1 <= dof <= MAX_DOF or buf[65] > JOINT_STATE_FLAG_BITS or not _zero(buf, 66, 72):
        return False
    if n != JOINT_FLOATS_OFFSET + 8 * (2 * dof + 6) + CRC_SIZE:
        return False
    block = buf[JOINT_FLOATS_OFFSET:n - CRC_SIZE].view(np.float64)
    return (_within(block, 0, dof, limits[_Q]) and _within(block, dof, 2 * dof, limits[_QD])
            and _within(block, 2 * dof, 2 * dof + 3, limits[_FORCE])
            and _within(block, 2 * dof + 3, 2 * dof + 6, limits[_TORQUE]))


@njit(**JIT)
def _torque_command(buf, n, limits):
    dof, mode = np.int64(buf[64]), np.int64(buf[65])
    if not 1 <= dof <= MAX_DOF or not 1 <= mode <= _MODE_MAX or not _zero(buf, 66, 72):
        return False
    held = mode == _IMPEDANCE
    count = dof * (1 + IMPEDANCE_FLOATS_PER_JOINT) if held else dof
    if n != JOINT_FLOATS_OFFSET + 8 * count + CRC_SIZE:
        return False
    block = buf[JOINT_FLOATS_OFFSET:n - CRC_SIZE].view(np.float64)
    if not _within(block, 0, dof, limits[_TAU]):
        return False
    if not held:
        return True
    return (_within(block, dof, 2 * dof, limits[_Q]) and _within(block, 2 * dof, 3 * dof,
                                                                 limits[_QD])
            and _within(block, 3 * dof, count, limits[_IMP]))


@njit(**JIT)
def _peer_pose(buf, n, limits):
    if n != PEER_POSE_SIZE + CRC_SIZE or buf[80] > _STATE_MAX or buf[81] > PEER_COMMAND_BITS:
        return False
    echo_seq, echo_stamp = _i63(buf, 64), _i63(buf, 72)
    if echo_seq < 0 or echo_stamp < 0 or (echo_seq == 0 and echo_stamp != 0):
        return False
    if not _zero(buf, 82, 88):
        return False
    b = buf[PEER_FLOATS_OFFSET:PEER_FLOATS_OFFSET + 8 * PEER_FLOATS].view(np.float64)
    unit = 1.0 + limits[_UNIT]
    if not (_within(b, 0, 3, limits[_POS]) and _within(b, 3, 7, unit)
            and _within(b, 7, 10, limits[_VEL]) and _within(b, 10, 13, limits[_OMEGA])
            and _within(b, 13, 16, limits[_FORCE]) and _within(b, 16, 19, limits[_TORQUE])
            and _within(b, 19, 20, limits[_ENERGY])):
        return False
    norm = np.sqrt(b[3] * b[3] + b[4] * b[4] + b[5] * b[5] + b[6] * b[6])
    return abs(norm - 1.0) <= limits[_UNIT] and b[19] >= 0.0


@njit(**JIT)
def hot_check(buf, crc, type_id, expect, limits):
    """``(verdict, seq, tick, stamp_ns)`` of the message in ``buf`` (a uint8 array of the
    whole message; ``crc`` its ``zlib.crc32``): ``OK`` when ``decode`` accepts it as a
    ``type_id`` message of the sender ``expect`` describes, else ``SLOW`` (the module
    docstring)."""
    n = buf.shape[0]
    if n < HEADER_SIZE + 8 + CRC_SIZE or buf[0] != _MAGIC0 or buf[1] != _MAGIC1:
        return SLOW, 0, 0, 0
    if buf[2] != SCHEMA_VERSION or buf[3] != type_id:
        return SLOW, 0, 0, 0
    for i in range(4):
        if buf[4 + i] != expect[i]:
            return SLOW, 0, 0, 0
    for i in range(32):
        if buf[32 + i] != expect[4 + i]:
            return SLOW, 0, 0, 0
    seq, tick, stamp = _i63(buf, 8), _i63(buf, 16), _i63(buf, 24)
    if seq < 1 or tick < 0 or stamp < 0:
        return SLOW, 0, 0, 0
    if crc != CRC_RESIDUE:
        return SLOW, 0, 0, 0
    if type_id == TYPE_JOINT_STATE:
        ok = _joint_state(buf, n, limits)
    elif type_id == TYPE_TORQUE_COMMAND:
        ok = _torque_command(buf, n, limits)
    elif type_id == TYPE_PEER_POSE:
        ok = _peer_pose(buf, n, limits)
    else:
        ok = False
    return (OK, seq, tick, stamp) if ok else (SLOW, 0, 0, 0)


_MODELS = {JointState: joint_state_model, TorqueCommand: torque_command_model,
           PeerPose: peer_pose_model}


class HotDecoder:
    """``decoder(payload)``: the message of ``payload`` if it is a well-formed
    ``expected_type`` from ``sender_id``, else ``None`` (then ``decode`` decides)."""

    __slots__ = ("_expect", "_limits", "_model", "_sender", "_type_id")

    def __init__(self, expected_type: type[MessageBase], sender_id: str,
                 limits: SanityLimits = DEFAULT_LIMITS) -> None:
        self._model = _MODELS[expected_type]
        self._type_id = expected_type.TYPE_ID
        self._expect = sender_pattern(sender_id)
        self._sender = sender_id
        self._limits = limit_vector(limits)
        warm_up()  # compiled (or loaded) now, not at the first message of a loop

    @classmethod
    def of(cls, expected_type, sender_id: str | None,
           limits: SanityLimits = DEFAULT_LIMITS) -> HotDecoder | None:
        """The decoder of a stream, or ``None`` where it has none (another message type, no
        expected sender, a sender id no message can carry)."""
        if expected_type not in _MODELS or sender_id is None or sender_pattern(sender_id) is None:
            return None
        return cls(expected_type, sender_id, limits)

    def __call__(self, payload: object) -> MessageBase | None:
        if type(payload) is not bytes:
            return None
        verdict, seq, tick, stamp_ns = hot_check(
            np.frombuffer(payload, dtype=np.uint8), zlib.crc32(payload), self._type_id,
            self._expect, self._limits)
        if verdict != OK:
            return None
        return self._model(payload, {"schema_version": SCHEMA_VERSION, "sender_id": self._sender,
                                     "seq": seq, "tick": tick, "stamp_ns": stamp_ns})


def warm_up() -> None:
    """Compile (or load from the cache) :func:`hot_check`; once per process."""
    if hot_check.signatures:
        return
    expect = sender_pattern("warm-up")
    empty = np.frombuffer(bytes(HEADER_SIZE + 8 + CRC_SIZE), dtype=np.uint8)  # read-only
    for type_id in (TYPE_JOINT_STATE, TYPE_TORQUE_COMMAND, TYPE_PEER_POSE):
        hot_check(empty, 0, type_id, expect, limit_vector(DEFAULT_LIMITS))
