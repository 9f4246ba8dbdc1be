"""Fuzzing the decoder: nothing but DecodeError may leave ``decode``, whatever the bytes.

Random bytes, random bodies behind a valid prefix or header, truncations and extensions,
bit flips and byte overwrites of valid messages: about 22k hypothesis examples in all, plus
every single-bit flip and every truncation of one message of each type. Whatever decodes is
checked to be a genuinely valid message: binary messages re-encode to the very same bytes
(the encoding is canonical) and pydantic accepts the decoded values.
"""

from __future__ import annotations

import json
import struct

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from teleop_wire import (
    DECODE_REASONS,
    DecodeError,
    JointState,
    LoopStats,
    MessageBase,
    PeerPose,
    Status,
    TorqueCommand,
    decode,
    encode,
)
from teleop_wire.binary import MAGIC
from tests.core.test_messages import VALID


def fuzz(max_examples: int):
    return settings(
        deadline=None,
        max_examples=max_examples,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    )


BINARY_TYPES = (JointState, TorqueCommand, PeerPose)


def check_decode(buf) -> MessageBase | None:
    """Decode ``buf``; a rejection must carry a known reason, an acceptance must be valid."""
    try:
        msg = decode(buf)
    except DecodeError as exc:
        assert exc.reason in DECODE_REASONS
        return None
    assert isinstance(msg, MessageBase)
    again = encode(msg)
    if type(msg) in BINARY_TYPES:
        assert again == bytes(buf)
    assert decode(again) == msg
    assert type(msg).model_validate(msg.model_dump()) == msg
    return msg


def _pool() -> list[bytes]:
    """Valid messages of every type and several sizes, values spread over their ranges."""
    rng = np.random.default_rng(7)
    pool = [encode(cls(**fields)) for cls, fields in VALID.items()]
    for i, dof in enumerate((1, 2, 6, 7, 16)):
        head = {"sender_id": f"hw-{i}é", "seq": 1 + 977 * i, "tick": 13 * i, "stamp_ns": 10**i}
        wrench = np.concatenate((rng.uniform(-1e5, 1e5, 3), rng.uniform(-1e4, 1e4, 3)))
        q, qd = rng.uniform(-100, 100, dof), rng.uniform(-1e3, 1e3, dof)
        pool.append(encode(JointState(**head, q=q, qd=qd, wrench=wrench, flags=i % 8)))
        tau = rng.uniform(-1e4, 1e4, dof)
        pool.append(encode(TorqueCommand(**head, tau=tau, mode=1 + i % 3)))
        eps = rng.normal(size=4)
        pose = dict(VALID[PeerPose], eps=eps / np.linalg.norm(eps), wrench=wrench, command=i)
        pool.append(encode(PeerPose(**dict(pose, **head, position_m=rng.uniform(-99, 99, 3)))))
        text = "é" * (40 * i)
        pool.append(encode(Status(**head, state=i, text=text, counters={"a": i, "b": 2**40})))
    return pool


POOL = _pool()
encoded = st.sampled_from(POOL)


@fuzz(4000)
@given(st.binary(max_size=400))
@pytest.mark.slow
def test_random_bytes(buf):
    check_decode(buf)


@fuzz(4000)
@given(st.integers(0, 7), st.integers(0, 6), st.binary(max_size=320))
@pytest.mark.slow
def test_random_bytes_behind_a_valid_prefix(version, type_id, rest):
    check_decode(MAGIC + bytes([version, type_id]) + rest)


@fuzz(4000)
@given(encoded, st.binary(max_size=320))
@pytest.mark.slow
def test_random_bodies_behind_a_valid_header(message, body):
    check_decode(message[:64] + body)


@fuzz(3000)
@given(encoded, st.data())
@pytest.mark.slow
def test_truncations_and_extensions(message, data):
    cut = data.draw(st.integers(0, len(message)), label="cut")
    tail = data.draw(st.binary(max_size=16), label="tail")
    check_decode(message[:cut] + tail)


@fuzz(5000)
@given(encoded, st.data())
@pytest.mark.slow
def test_bit_flips(message, data):
    bits = len(message) * 8
    flips = data.draw(st.lists(st.integers(0, bits - 1), min_size=1, max_size=8), label="flips")
    buf = bytearray(message)
    for bit in flips:
        buf[bit // 8] ^= 1 << (bit % 8)
    check_decode(buf)


@fuzz(2000)
@given(encoded, st.data())
@pytest.mark.slow
def test_byte_overwrites(message, data):
    offset = data.draw(st.integers(0, len(message) - 1), label="offset")
    new = data.draw(st.binary(min_size=1, max_size=16), label="new")
    check_decode(memoryview(message[:offset] + new + message[offset + len(new) :]))


_scalars = st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8)
_json_values = st.one_of(
    _scalars,
    st.lists(_scalars, max_size=3),
    st.dictionaries(st.text(max_size=6), _scalars, max_size=3),
)
_BODY_KEYS = [*Status.BODY_FIELDS, *LoopStats.BODY_FIELDS, "seq", "x"]


@fuzz(1000)
@given(
    st.sampled_from([Status, LoopStats]),
    st.dictionaries(st.sampled_from(_BODY_KEYS), _json_values, max_size=3),
    st.booleans(),
)
@pytest.mark.slow
def test_random_json_bodies(cls, changes, start_valid):
    """Random values, starting from a valid body or from nothing."""
    body = dict(_VALID_BODIES[cls]) if start_valid else {}
    body.update(changes)
    text = json.dumps(body, allow_nan=True).encode()
    check_decode(_JSON_HEADERS[cls] + struct.pack("<I", len(text)) + text)


_JSON_HEADERS = {cls: encode(cls(**VALID[cls]))[:64] for cls in (Status, LoopStats)}
_VALID_BODIES = {
    cls: cls(**VALID[cls]).model_dump(mode="json", include=set(cls.BODY_FIELDS))
    for cls in (Status, LoopStats)
}


@pytest.mark.parametrize("cls", list(VALID))
def test_every_single_bit_flip_and_truncation(cls):
    message = encode(cls(**VALID[cls]))
    accepted = 0
    for bit in range(len(message) * 8):
        buf = bytearray(message)
        buf[bit // 8] ^= 1 << (bit % 8)
        accepted += check_decode(bytes(buf)) is not None
    for cut in range(len(message)):
        assert check_decode(message[:cut]) is None
    # the CRC-32 trailer detects every single-bit error, wherever it is (also in itself)
    assert accepted == 0
