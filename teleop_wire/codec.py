"""``encode(msg) -> bytes`` and ``decode(buf) -> msg``: the public codec.

``decode`` validates everything (length, magic, version, type, the CRC-32 trailer, header,
array lengths, finiteness, sanity bounds, unit quaternion, enum values) and raises
:class:`DecodeError` with a machine-readable ``reason`` (``checks.DECODE_REASONS``). Nothing
else escapes it, whatever the input. Checks run in the order given in docs/protocol.md and
the first failure is reported.

``encode`` trusts the model's values (the constructor validated them) and only refuses what
cannot be represented on the wire (``ValueError``): a receiver validates everything anyway.
The hot-path bodies are packed by :mod:`teleop_wire.binary`; the low-rate messages' JSON
bodies are here (docs/protocol.md, "JSON-bodied messages"): after the 64-byte header,
``json_len`` (u32), then exactly ``json_len`` bytes of UTF-8 JSON holding one object with the
message's body fields. The JSON is parsed strictly: no NaN/Infinity literals, no duplicate
keys, no header field names; the object is then validated by the pydantic model, whose errors
map to decode reasons via ``reason_of``.
"""

from __future__ import annotations

import json
import struct
import zlib
from collections.abc import Callable
from typing import Any, NoReturn

from pydantic import ValidationError

from teleop_wire.binary import (
    CRC,
    CRC_SIZE,
    HEADER_SIZE,
    JSON_BODY,
    JSON_OFFSET,
    MAGIC,
    MAX_MESSAGE_BYTES,
    TYPE_ESTOP,
    TYPE_ESTOP_STATE,
    TYPE_JOINT_STATE,
    TYPE_LOOP_STATS,
    TYPE_PEER_POSE,
    TYPE_SITE_CLOCK,
    TYPE_STATUS,
    TYPE_TORQUE_COMMAND,
    decode_joint_state,
    decode_peer_pose,
    decode_torque_command,
    encode_joint_state,
    encode_peer_pose,
    encode_torque_command,
    pack_header,
    read_header,
)
from teleop_wire.checks import (
    DEFAULT_LIMITS,
    DecodeError,
    MessageValueError,
    SanityLimits,
    reason_of,
)
from teleop_wire.header import SUPPORTED_VERSIONS, MessageBase
from teleop_wire.reports import EStop, EStopState, LoopStats, SiteClock, Status
from teleop_wire.schemas import JointState, PeerPose, TorqueCommand

__all__ = ["MESSAGE_TYPES", "decode", "decode_json_body", "encode", "encode_json_body"]

#: Wire type id → message class.
MESSAGE_TYPES: dict[int, type[MessageBase]] = {
    TYPE_JOINT_STATE: JointState,
    TYPE_TORQUE_COMMAND: TorqueCommand,
    TYPE_PEER_POSE: PeerPose,
    TYPE_STATUS: Status,
    TYPE_LOOP_STATS: LoopStats,
    TYPE_SITE_CLOCK: SiteClock,
    TYPE_ESTOP: EStop,
    TYPE_ESTOP_STATE: EStopState,
}

_ENCODERS: dict[type, Callable[[Any], bytes]] = {
    JointState: encode_joint_state,
    TorqueCommand: encode_torque_command,
    PeerPose: encode_peer_pose,
    Status: lambda m: encode_json_body(m, TYPE_STATUS),
    LoopStats: lambda m: encode_json_body(m, TYPE_LOOP_STATS),
    SiteClock: lambda m: encode_json_body(m, TYPE_SITE_CLOCK),
    EStop: lambda m: encode_json_body(m, TYPE_ESTOP),
    EStopState: lambda m: encode_json_body(m, TYPE_ESTOP_STATE),
}

_DECODERS: dict[int, Callable[[bytes, dict, SanityLimits], MessageBase]] = {
    TYPE_JOINT_STATE: decode_joint_state,
    TYPE_TORQUE_COMMAND: decode_torque_command,
    TYPE_PEER_POSE: decode_peer_pose,
    TYPE_STATUS: lambda b, h, lim: decode_json_body(b, h, Status, lim),
    TYPE_LOOP_STATS: lambda b, h, lim: decode_json_body(b, h, LoopStats, lim),
    TYPE_SITE_CLOCK: lambda b, h, lim: decode_json_body(b, h, SiteClock, lim),
    TYPE_ESTOP: lambda b, h, lim: decode_json_body(b, h, EStop, lim),
    TYPE_ESTOP_STATE: lambda b, h, lim: decode_json_body(b, h, EStopState, lim),
}

for _type_id, _cls in MESSAGE_TYPES.items():
    assert _cls.TYPE_ID == _type_id, _cls


def encode(msg: MessageBase) -> bytes:
    """The wire bytes of ``msg`` (docs/protocol.md). ``ValueError`` if not representable."""
    encoder = _ENCODERS.get(type(msg))
    if encoder is None:
        raise TypeError(f"not a message type: {type(msg).__name__}")
    try:
        data = encoder(msg)
    except struct.error as exc:
        raise ValueError(f"{type(msg).__name__}: field out of its wire range ({exc})") from None
    return data + CRC.pack(zlib.crc32(data))


def decode(
    buf: bytes | bytearray | memoryview,
    expected_type: type[MessageBase] | tuple[type[MessageBase], ...] | None = None,
    *,
    limits: SanityLimits = DEFAULT_LIMITS,
) -> MessageBase:
    """Decode and fully validate one message; raise :class:`DecodeError` on any problem.

    ``expected_type`` (a class or tuple of classes) turns any other type into
    ``wrong_type``. ``limits`` sets the sanity bounds. Returned vectors are read-only
    views of an immutable copy of ``buf``: later changes to ``buf`` do not affect them.
    """
    try:
        return _decode(buf, expected_type, limits)
    except DecodeError:
        raise
    except MessageValueError as exc:
        raise DecodeError(exc.reason, str(exc)) from None
    except Exception as exc:  # whatever the bytes, only DecodeError leaves decode
        raise DecodeError("undecodable", f"{type(exc).__name__}: {exc}") from None


def _decode(buf: object, expected_type: type | tuple[type, ...] | None,
            limits: SanityLimits) -> MessageBase:
    if type(buf) is not bytes:
        if not isinstance(buf, bytes | bytearray | memoryview):
            raise DecodeError("undecodable", f"not a bytes-like object: {type(buf).__name__}")
        if isinstance(buf, memoryview) and buf.nbytes > MAX_MESSAGE_BYTES:
            raise DecodeError("undecodable", f"longer than {MAX_MESSAGE_BYTES} bytes")
        buf = bytes(buf)
    n = len(buf)
    if n > MAX_MESSAGE_BYTES:
        raise DecodeError("undecodable", f"longer than {MAX_MESSAGE_BYTES} bytes")
    if n < 4 or buf[:2] != MAGIC:
        raise DecodeError("undecodable", "bad magic or shorter than 4 bytes")
    if buf[2] not in SUPPORTED_VERSIONS:
        raise DecodeError("wrong_version", f"schema version {buf[2]}")
    type_id = buf[3]
    cls = MESSAGE_TYPES.get(type_id)
    if cls is None:
        raise DecodeError("wrong_type", f"unknown type id {type_id}")
    if expected_type is not None and not _is_expected(cls, expected_type):
        raise DecodeError("wrong_type", f"got {cls.__name__}")
    if n < HEADER_SIZE + CRC_SIZE:
        raise DecodeError("undecodable", f"{n} bytes is shorter than the header and checksum")
    body = buf[:-CRC_SIZE]
    if zlib.crc32(body) != CRC.unpack_from(buf, n - CRC_SIZE)[0]:
        raise DecodeError("undecodable", "checksum mismatch (CRC-32 of the message)")
    return _DECODERS[type_id](body, read_header(body), limits)


def _is_expected(cls: type, expected_type: type | tuple[type, ...]) -> bool:
    if isinstance(expected_type, tuple):
        return cls in expected_type
    return cls is expected_type


# --- JSON bodies -------------------------------------------------------------------------

_HEADER_FIELDS = frozenset(MessageBase.model_fields)


def encode_json_body(msg: MessageBase, type_id: int) -> bytes:
    """Header + u32 length + compact JSON of ``msg``'s body fields."""
    body = msg.model_dump(mode="json", include=set(msg.BODY_FIELDS))
    text = json.dumps(body, separators=(",", ":"), ensure_ascii=False, allow_nan=False)
    data = text.encode("utf-8")
    if JSON_OFFSET + len(data) > MAX_MESSAGE_BYTES:
        raise ValueError(f"{type(msg).__name__}: JSON body of {len(data)} bytes is too long")
    return b"".join((pack_header(msg, type_id), JSON_BODY.pack(len(data)), data))


def _reject_constant(name: str) -> NoReturn:
    raise DecodeError("non_finite", f"JSON constant {name}")


def _object_without_duplicates(pairs: list[tuple[str, object]]) -> dict:
    obj = dict(pairs)
    if len(obj) != len(pairs):
        raise DecodeError("undecodable", "duplicate key in JSON object")
    return obj


def decode_json_body(
    buf: bytes, header: dict, cls: type[MessageBase], limits: SanityLimits
) -> MessageBase:
    if len(buf) < JSON_OFFSET:
        raise DecodeError("undecodable", "truncated before the JSON length")
    (length,) = JSON_BODY.unpack_from(buf, 64)
    if len(buf) != JSON_OFFSET + length:
        raise DecodeError("undecodable", f"length {len(buf)}, expected {JSON_OFFSET + length}")
    try:
        text = buf[JSON_OFFSET:].decode("utf-8")
    except UnicodeDecodeError:
        raise DecodeError("undecodable", "JSON body is not UTF-8") from None
    try:
        body = json.loads(
            text, parse_constant=_reject_constant, object_pairs_hook=_object_without_duplicates
        )
    except DecodeError:
        raise
    except (ValueError, RecursionError) as exc:
        raise DecodeError("undecodable", f"bad JSON ({type(exc).__name__})") from None
    if not isinstance(body, dict):
        raise DecodeError("undecodable", "JSON body is not an object")
    if not _HEADER_FIELDS.isdisjoint(body):
        raise DecodeError("undecodable", "JSON body repeats a header field")
    header.update(body)
    try:
        return cls.model_validate(header, context={"limits": limits})
    except ValidationError as exc:
        raise DecodeError(reason_of(exc), str(exc.errors()[0].get("msg", ""))) from None
