"""Packing and checking the 64-byte header, and building models without re-validation.

:func:`construct` is the fast equivalent of ``Model.model_construct(**fields)`` with every
field given: the decoder has already checked every value with the schema's own checks, so
pydantic validation would only repeat them (and costs several microseconds).
"""

from __future__ import annotations

import struct

from teleop_core.messages.errors import DecodeError
from teleop_core.messages.fields import MAX_SENDER_ID_BYTES
from teleop_core.messages.header import MessageBase
from teleop_core.messages.layout import HEADER, HEADER_SIZE, MAGIC

__all__ = ["construct", "pack_header", "read_header"]

_ZERO_PAD = bytes(MAX_SENDER_ID_BYTES)
_NO_RESERVED = bytes(3)
_set = object.__setattr__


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


def construct(cls: type[MessageBase], fields: dict) -> MessageBase:
    """``cls.model_construct(**fields)`` for a complete, already checked ``fields`` dict.

    ``fields`` must hold every field of ``cls`` in declaration order.
    """
    msg = cls.__new__(cls)
    _set(msg, "__dict__", fields)
    _set(msg, "__pydantic_fields_set__", set(fields))
    _set(msg, "__pydantic_extra__", None)
    _set(msg, "__pydantic_private__", None)
    return msg


assert HEADER_SIZE == 64
