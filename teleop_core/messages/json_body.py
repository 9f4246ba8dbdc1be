"""JSON bodies of the low-rate messages (docs/protocol.md, "JSON-bodied messages").

Layout after the 64-byte header: ``json_len`` (u32), then exactly ``json_len`` bytes of
UTF-8 JSON holding one object with the message's body fields. The JSON is parsed strictly:
no NaN/Infinity literals, no duplicate keys, no header field names; the object is then
validated by the pydantic model, whose errors map to decode reasons via ``reason_of``.
"""

from __future__ import annotations

import json

from pydantic import ValidationError

from teleop_core.messages.errors import DecodeError, reason_of
from teleop_core.messages.header import MessageBase
from teleop_core.messages.layout import JSON_BODY, JSON_OFFSET, MAX_MESSAGE_BYTES
from teleop_core.messages.limits import SanityLimits
from teleop_core.messages.wire_header import pack_header

__all__ = ["decode_json_body", "encode_json_body"]

_HEADER_FIELDS = frozenset(MessageBase.model_fields)


def encode_json_body(msg: MessageBase, type_id: int) -> bytes:
    """Header + u32 length + compact JSON of ``msg``'s body fields."""
    body = msg.model_dump(mode="json", include=set(msg.BODY_FIELDS))
    text = json.dumps(body, separators=(",", ":"), ensure_ascii=False, allow_nan=False)
    data = text.encode("utf-8")
    if JSON_OFFSET + len(data) > MAX_MESSAGE_BYTES:
        raise ValueError(f"{type(msg).__name__}: JSON body of {len(data)} bytes is too long")
    return b"".join((pack_header(msg, type_id), JSON_BODY.pack(len(data)), data))


def _reject_constant(name: str):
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
