"""Hot-path encoders that write a message's bytes straight from the sender's values.

:func:`~teleop_wire.codec.encode` takes a message model; a loop that sends one JointState,
TorqueCommand or PeerPose per tick would build a model per tick only to take it apart again.
A packer holds the message's bytes (docs/protocol.md §2b-§4) in one preallocated buffer
whose constant parts (magic, version, type, sender id, reserved bytes, dof) are written
once; :meth:`pack` writes the header's ``seq``, ``tick``, ``stamp_ns``, the body's values
and the CRC-32 trailer, and returns the bytes: the same bytes as ``encode`` of the model
with those fields (tests/core/test_packers.py).

Like ``encode``, a packer trusts its values (they come from the sender's own nodes) and
refuses only what does not fit the layout (``ValueError``: a vector of the wrong length);
every receiver validates everything.
"""

from __future__ import annotations

import struct
import zlib

import numpy as np

from teleop_wire.binary import (
    CRC,
    HEADER,
    JOINT_FLOATS_OFFSET,
    MAGIC,
    PEER_BODY,
    PEER_FLOATS,
    PEER_FLOATS_OFFSET,
    TYPE_JOINT_STATE,
    TYPE_PEER_POSE,
    TYPE_TORQUE_COMMAND,
)
from teleop_wire.header import MAX_SENDER_ID_BYTES, SCHEMA_VERSION
from teleop_wire.schemas import IMPEDANCE_FLOATS_PER_JOINT

__all__ = ["JointStatePacker", "PeerPosePacker", "TorqueCommandPacker"]

_SEQ_TICK_STAMP = struct.Struct("<QqQ")  # header bytes 8..31
_PEER_PREFIX = struct.Struct("<QQBB")  # PeerPose body bytes 64..81 (then 6 reserved)


class _Packer:
    """One message layout: ``floats`` float64 values from byte ``offset``."""

    def __init__(self, sender_id: str, type_id: int, offset: int, floats: int) -> None:
        sid = sender_id.encode("utf-8")
        if not 1 <= len(sid) <= MAX_SENDER_ID_BYTES:
            raise ValueError(f"sender_id: 1..{MAX_SENDER_ID_BYTES} UTF-8 bytes, got {len(sid)}")
        self.size = offset + 8 * floats
        self._buf = bytearray(self.size + CRC.size)
        HEADER.pack_into(self._buf, 0, MAGIC, SCHEMA_VERSION, type_id, len(sid), bytes(3),
                         0, 0, 0, sid)
        self._floats = np.frombuffer(self._buf, dtype="<f8", count=floats, offset=offset)
        self._body = memoryview(self._buf)[: self.size]

    def _finish(self, seq: int, tick: int, stamp_ns: int) -> bytes:
        try:
            _SEQ_TICK_STAMP.pack_into(self._buf, 8, seq, tick, stamp_ns)
        except struct.error as exc:
            raise ValueError(f"header field out of its wire range ({exc})") from None
        CRC.pack_into(self._buf, self.size, zlib.crc32(self._body))
        return bytes(self._buf)


class JointStatePacker(_Packer):
    """JointState (§4.1) of a ``dof``-joint arm."""

    def __init__(self, sender_id: str, dof: int) -> None:
        super().__init__(sender_id, TYPE_JOINT_STATE, JOINT_FLOATS_OFFSET, 2 * dof + 6)
        self.dof = dof
        self._buf[64] = dof

    def pack(self, seq: int, tick: int, stamp_ns: int, q: np.ndarray, qd: np.ndarray,
             wrench: np.ndarray, flags: int) -> bytes:
        n, f = self.dof, self._floats
        f[:n], f[n:2 * n], f[2 * n:] = _checked(q, n), _checked(qd, n), _checked(wrench, 6)
        self._buf[65] = int(flags)
        return self._finish(seq, tick, stamp_ns)


class TorqueCommandPacker(_Packer):
    """TorqueCommand (§4.2) of a ``dof``-joint arm; ``held``: mode IMPEDANCE, with the
    14 ``dof`` values of the held linearisation after ``tau``."""

    def __init__(self, sender_id: str, dof: int, held: bool) -> None:
        floats = dof * (1 + IMPEDANCE_FLOATS_PER_JOINT) if held else dof
        super().__init__(sender_id, TYPE_TORQUE_COMMAND, JOINT_FLOATS_OFFSET, floats)
        self.dof, self.held = dof, held
        self._buf[64] = dof

    def pack(self, seq: int, tick: int, stamp_ns: int, tau: np.ndarray, mode: int,
             impedance: np.ndarray | None = None) -> bytes:
        n, f = self.dof, self._floats
        f[:n] = _checked(tau, n)
        if self.held:
            f[n:] = _checked(impedance, IMPEDANCE_FLOATS_PER_JOINT * n)
        elif impedance is not None:
            raise ValueError("impedance: this packer is for commands without one")
        self._buf[65] = int(mode)
        return self._finish(seq, tick, stamp_ns)


class PeerPosePacker(_Packer):
    """PeerPose (§4.3)."""

    def __init__(self, sender_id: str) -> None:
        super().__init__(sender_id, TYPE_PEER_POSE, PEER_FLOATS_OFFSET, PEER_FLOATS)
        assert PEER_BODY.size == _PEER_PREFIX.size + 6

    def pack(self, seq: int, tick: int, stamp_ns: int, position_m: np.ndarray,
             eps: np.ndarray, linear_m_per_s: np.ndarray, angular_rad_per_s: np.ndarray,
             wrench: np.ndarray, energy_in_j: float, echo_seq: int, echo_stamp_ns: int,
             state: int, command: int) -> bytes:
        f = self._floats
        f[0:3], f[3:7] = _checked(position_m, 3), _checked(eps, 4)
        f[7:10], f[10:13] = _checked(linear_m_per_s, 3), _checked(angular_rad_per_s, 3)
        f[13:19], f[19] = _checked(wrench, 6), energy_in_j
        try:
            _PEER_PREFIX.pack_into(self._buf, 64, echo_seq, echo_stamp_ns, int(state),
                                   int(command))
        except struct.error as exc:
            raise ValueError(f"PeerPose field out of its wire range ({exc})") from None
        return self._finish(seq, tick, stamp_ns)


def _checked(values: object, length: int) -> np.ndarray:
    """``values`` as a float array of ``length``; ``ValueError`` otherwise (as ``encode``)."""
    if type(values) is not np.ndarray or values.shape != (length,):
        arr = np.asarray(values, dtype=float)
        if arr.shape != (length,):
            raise ValueError(f"cannot encode shape {arr.shape} as {length} values")
        return arr
    return values
