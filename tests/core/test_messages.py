"""Message schemas and codec: round trips, every rejection reason, both validation paths."""

from __future__ import annotations

import math
import struct
import zlib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from teleop_wire import (
    DECODE_REASONS,
    DEFAULT_LIMITS,
    DecodeError,
    JointState,
    JointStateFlags,
    LoopStats,
    PeerCommand,
    PeerPose,
    SafetyState,
    SanityLimits,
    SiteClock,
    Status,
    TorqueCommand,
    TorqueMode,
    decode,
    encode,
    reason_of,
)
from teleop_wire.header import construct

ROUND_TRIP = settings(deadline=None, max_examples=150)

# ---------------------------------------------------------------- strategies (shared with fuzz)

_SENDER_CHARS = st.characters(codec="utf-8", categories=("L", "N", "P", "S", "Zs"))
sender_ids = st.text(_SENDER_CHARS, min_size=1, max_size=10).filter(
    lambda s: len(s.encode()) <= 32 and s.isprintable()
)


@st.composite
def headers(draw) -> dict:
    return {
        "sender_id": draw(sender_ids),
        "seq": draw(st.integers(1, 2**64 - 1)),
        "tick": draw(st.integers(0, 2**63 - 1)),
        "stamp_ns": draw(st.integers(0, 2**64 - 1)),
    }


def _vectors(n: int, bound: float):
    return st.lists(st.floats(-bound, bound, allow_nan=False), min_size=n, max_size=n)


@st.composite
def quaternions(draw) -> list[float]:
    raw = draw(st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4).filter(
        lambda v: math.fsum(x * x for x in v) > 0.01
    ))  # fmt: skip
    norm = math.sqrt(math.fsum(x * x for x in raw))
    return [x / norm for x in raw]


@st.composite
def joint_states(draw) -> JointState:
    dof = draw(st.integers(1, 16))
    return JointState(
        **draw(headers()),
        q=draw(_vectors(dof, 100.0)),
        qd=draw(_vectors(dof, 1e3)),
        wrench=draw(_vectors(3, 1e5)) + draw(_vectors(3, 1e4)),
        flags=draw(st.sampled_from(list(JointStateFlags))),
    )


@st.composite
def torque_commands(draw) -> TorqueCommand:
    dof = draw(st.integers(1, 16))
    mode = draw(st.sampled_from(TorqueMode))
    held = draw(_vectors(14 * dof, 100.0)) if mode == TorqueMode.IMPEDANCE else None
    return TorqueCommand(**draw(headers()), tau=draw(_vectors(dof, 1e4)), mode=mode,
                         impedance=held)


@st.composite
def peer_poses(draw) -> PeerPose:
    echo_seq = draw(st.integers(0, 2**64 - 1))
    return PeerPose(
        **draw(headers()),
        position_m=draw(_vectors(3, 100.0)),
        eps=draw(quaternions()),
        linear_velocity_m_per_s=draw(_vectors(3, 100.0)),
        angular_velocity_rad_per_s=draw(_vectors(3, 1e3)),
        wrench=draw(_vectors(3, 1e5)) + draw(_vectors(3, 1e4)),
        echo_seq=echo_seq,
        echo_stamp_ns=draw(st.integers(0, 2**64 - 1)) if echo_seq else 0,
        state=draw(st.sampled_from(SafetyState)),
        command=PeerCommand(draw(st.integers(0, 7))),
    )


_counters = st.dictionaries(st.text(min_size=1, max_size=12), st.integers(0, 2**63 - 1), max_size=5)
_durations = st.floats(0.0, 3.6e9)


@st.composite
def statuses(draw) -> Status:
    return Status(
        **draw(headers()),
        state=draw(st.sampled_from(SafetyState)),
        text=draw(st.text(max_size=40)),
        counters=draw(_counters),
    )


@st.composite
def loop_stats(draw) -> LoopStats:
    return LoopStats(
        **draw(headers()),
        ticks=draw(st.integers(0, 2**63 - 1)),
        period_p50_us=draw(_durations),
        period_p99_us=draw(_durations),
        compute_p50_us=draw(_durations),
        compute_p99_us=draw(_durations),
        deadline_misses=draw(st.integers(0, 2**63 - 1)),
        rejected=draw(_counters),
    )


@st.composite
def site_clocks(draw) -> SiteClock:
    return SiteClock(
        **draw(headers()),
        epoch_unix_ns=draw(st.integers(0, 2**64 - 1)),
        period_ns=draw(st.integers(1, 10**9)),
        started=draw(st.booleans()),
    )


messages = st.one_of(joint_states(), torque_commands(), peer_poses(), statuses(), loop_stats(),
                     site_clocks())

# ---------------------------------------------------------------------------- round trips


def _check_round_trip(msg) -> None:
    data = encode(msg)
    back = decode(data)
    assert type(back) is type(msg)
    assert back == msg
    assert encode(back) == data
    assert decode(data, type(msg)) == msg
    # the fast path builds the same object the pydantic path does
    assert type(msg).model_validate(back.model_dump()) == back
    assert back.model_fields_set == set(type(msg).model_fields)
    for value in back.__dict__.values():
        if isinstance(value, np.ndarray):
            assert value.dtype == np.float64 and not value.flags.writeable


@ROUND_TRIP
@given(joint_states())
def test_joint_state_round_trip(msg):
    _check_round_trip(msg)
    assert len(encode(msg)) == 72 + 8 * (2 * msg.dof + 6) + 4  # + the CRC-32 trailer


@ROUND_TRIP
@given(torque_commands())
def test_torque_command_round_trip(msg):
    _check_round_trip(msg)
    floats = msg.dof * (15 if msg.mode == TorqueMode.IMPEDANCE else 1)  # + q_ref, qd_ref, 2 S
    assert len(encode(msg)) == 72 + 8 * floats + 4


@ROUND_TRIP
@given(peer_poses())
def test_peer_pose_round_trip(msg):
    _check_round_trip(msg)
    assert len(encode(msg)) == 252


@ROUND_TRIP
@given(st.one_of(statuses(), loop_stats(), site_clocks()))
def test_json_bodied_round_trip(msg):
    _check_round_trip(msg)


# ------------------------------------------------------- one valid example of each type

_H = {"sender_id": "slave-ctl", "seq": 5, "tick": 10, "stamp_ns": 1000}
VALID = {
    JointState: dict(_H, q=[0.1] * 7, qd=[0.0] * 7, wrench=[1.0, 2, 3, 0.1, 0.2, 0.3]),
    TorqueCommand: dict(_H, tau=[1.0] * 7, mode=TorqueMode.TORQUE),
    PeerPose: dict(
        _H,
        position_m=[0.5, 0.0, 0.4],
        eps=[0.0, 0.0, 0.6, 0.8],
        linear_velocity_m_per_s=[0.1, 0.0, 0.0],
        angular_velocity_rad_per_s=[0.0, 0.2, 0.0],
        echo_seq=4,
        echo_stamp_ns=900,
        state=SafetyState.ENGAGED,
    ),
    Status: dict(_H, state=SafetyState.HOLD, text="peer stale", counters={"stale": 2}),
    LoopStats: dict(
        _H, ticks=10, period_p50_us=1000.0, period_p99_us=1100.0, compute_p50_us=80.0
    ),
    SiteClock: dict(_H, epoch_unix_ns=1_765_000_000_000_000_000, period_ns=1_000_000,
                    started=True),
}


def valid_bytes(cls) -> bytes:
    return encode(cls(**VALID[cls]))


def raw_bytes(cls, **override) -> bytes:
    """Encode without validation (model_construct), to craft invalid wire messages."""
    return encode(cls.model_construct(**{**VALID[cls], **override}))


def reason(buf, *args, **kwargs) -> str:
    with pytest.raises(DecodeError) as info:
        decode(buf, *args, **kwargs)
    assert info.value.reason in DECODE_REASONS
    return info.value.reason


def sealed(body: bytes) -> bytes:
    """``body`` with its CRC-32 trailer (what the encoder appends)."""
    return body + struct.pack("<I", zlib.crc32(body))


def patched(data: bytes, offset: int, new: bytes) -> bytes:
    """``data`` with ``new`` written at ``offset`` and the checksum recomputed: a crafted
    message (as a buggy or hostile sender would produce), to reach the checks behind the CRC."""
    body = data[:-4]
    return sealed(body[:offset] + new + body[offset + len(new) :])


# ------------------------------------------------- invalid values: both paths, same reason

_NAN, _INF = float("nan"), float("inf")
SAME_WAY = [
    (JointState, {"q": [_NAN] + [0.0] * 6}, "non_finite"),
    (JointState, {"qd": [_INF] * 7}, "non_finite"),
    (JointState, {"wrench": [0, 0, 0, 0, 0, -_INF]}, "non_finite"),
    (JointState, {"q": [101.0] + [0.0] * 6}, "out_of_range"),
    (JointState, {"qd": [0.0] * 6 + [-1001.0]}, "out_of_range"),
    (JointState, {"wrench": [1.01e5, 0, 0, 0, 0, 0]}, "out_of_range"),
    (JointState, {"wrench": [0, 0, 0, 0, 2e4, 0]}, "out_of_range"),
    (JointState, {"q": [1e300] * 7, "qd": [_NAN] * 7}, "non_finite"),
    (JointState, {"q": [], "qd": []}, "out_of_range"),
    (JointState, {"q": [0.0] * 17, "qd": [0.0] * 17}, "out_of_range"),
    (JointState, {"flags": 32}, "out_of_range"),
    (JointState, {"seq": 0}, "out_of_range"),
    (JointState, {"tick": -1}, "out_of_range"),
    (JointState, {"schema_version": 3}, "wrong_version"),
    (JointState, {"sender_id": ""}, "undecodable"),
    (JointState, {"sender_id": "tab\there"}, "undecodable"),
    (TorqueCommand, {"tau": [0.0, _NAN]}, "non_finite"),
    (TorqueCommand, {"tau": [2e4]}, "out_of_range"),
    (TorqueCommand, {"tau": []}, "out_of_range"),
    (TorqueCommand, {"mode": 0}, "out_of_range"),
    (TorqueCommand, {"mode": 5}, "out_of_range"),
    (PeerPose, {"position_m": [_NAN, 0, 0]}, "non_finite"),
    (PeerPose, {"eps": [0, 0, 0, _INF]}, "non_finite"),
    (PeerPose, {"angular_velocity_rad_per_s": [0, _NAN, 0]}, "non_finite"),
    (PeerPose, {"position_m": [0, 0, 1e9]}, "out_of_range"),
    (PeerPose, {"linear_velocity_m_per_s": [0, 101.0, 0]}, "out_of_range"),
    (PeerPose, {"wrench": [0, 0, 2e5, 0, 0, 0]}, "out_of_range"),
    (PeerPose, {"eps": [0, 0, 0, 1.0011]}, "out_of_range"),
    (PeerPose, {"eps": [0, 0, 0, 0]}, "out_of_range"),
    (PeerPose, {"eps": [0.5, 0.5, 0.5, 0.4]}, "out_of_range"),
    (PeerPose, {"state": 7}, "out_of_range"),
    (PeerPose, {"command": 8}, "out_of_range"),
    (PeerPose, {"echo_seq": 0, "echo_stamp_ns": 5}, "out_of_range"),
    (PeerPose, {"energy_in_j": -1e-3}, "out_of_range"),
    (PeerPose, {"energy_in_j": _NAN}, "non_finite"),
    (PeerPose, {"energy_in_j": 2e9}, "out_of_range"),
    (Status, {"state": 7}, "out_of_range"),
    (Status, {"counters": {"x": -1}}, "out_of_range"),
    (Status, {"counters": {"": 1}}, "out_of_range"),
    (Status, {"text": "x" * 1025}, "out_of_range"),
    (LoopStats, {"period_p50_us": -1.0}, "out_of_range"),
    (LoopStats, {"ticks": -1}, "out_of_range"),
    (LoopStats, {"rejected": {"stale": 2**63}}, "out_of_range"),
    (SiteClock, {"period_ns": 0}, "out_of_range"),
    (SiteClock, {"epoch_unix_ns": -1}, "out_of_range"),
]


@pytest.mark.filterwarnings("ignore::UserWarning")  # pydantic warns serialising invalid enums
@pytest.mark.parametrize(("cls", "override", "expected"), SAME_WAY)
def test_invalid_values_rejected_by_both_paths_the_same_way(cls, override, expected):
    fields = {**VALID[cls], **override}
    with pytest.raises(ValidationError) as info:
        cls(**fields)
    assert reason_of(info.value) == expected
    assert reason(raw_bytes(cls, **override)) == expected


def test_values_at_the_bounds_are_accepted_by_both_paths():
    fields = dict(VALID[JointState], q=[100.0, -100.0], qd=[1e3, -1e3])
    fields["wrench"] = [1e5, -1e5, 0, 1e4, -1e4, 0]
    msg = JointState(**fields)
    assert decode(encode(msg)) == msg
    pose = PeerPose(**dict(VALID[PeerPose], eps=[0, 0, 0, 1.0009]))
    assert decode(encode(pose)) == pose


def test_sanity_limits_are_configurable_on_both_paths():
    tight = SanityLimits(joint_position_rad=1.0)
    data = raw_bytes(JointState, q=[2.0] * 7)
    assert decode(data).q[0] == 2.0
    assert reason(data, limits=tight) == "out_of_range"
    with pytest.raises(ValidationError) as info:
        JointState.model_validate(dict(VALID[JointState], q=[2.0] * 7), context={"limits": tight})
    assert reason_of(info.value) == "out_of_range"
    loose_quat = SanityLimits(unit_quaternion_tolerance=0.1)
    pose = raw_bytes(PeerPose, eps=[0, 0, 0, 1.05])
    assert reason(pose) == "out_of_range"
    assert decode(pose, limits=loose_quat).eps[3] == 1.05
    assert DEFAULT_LIMITS.joint_position_rad == 100.0


def test_mismatched_lengths_cannot_be_built_or_encoded():
    with pytest.raises(ValidationError):
        JointState(**dict(VALID[JointState], qd=[0.0] * 6))
    with pytest.raises(ValueError, match="qd"):
        raw_bytes(JointState, qd=[0.0] * 6)
    with pytest.raises(ValidationError):
        PeerPose(**dict(VALID[PeerPose], position_m=[0.0, 0.0]))
    with pytest.raises(ValueError, match="eps"):
        raw_bytes(PeerPose, eps=[0.0, 0.0, 1.0])
    with pytest.raises(ValueError, match="sender_id"):
        raw_bytes(TorqueCommand, sender_id="x" * 33)
    with pytest.raises(ValueError, match="wire range"):
        raw_bytes(TorqueCommand, seq=2**64)
    with pytest.raises(TypeError):
        encode(object())


# ------------------------------------------------------------- malformed bytes, by reason

ALL_TYPES = list(VALID)


@pytest.mark.parametrize("cls", ALL_TYPES)
def test_truncated_and_oversized_buffers_are_undecodable(cls):
    data = valid_bytes(cls)
    for cut in (0, 1, 3, 4, 63, 64, 65, 71, len(data) - 8, len(data) - 1):
        assert reason(data[:cut]) == "undecodable", cut
    assert reason(data + b"\x00") == "undecodable"
    assert reason(data + data) == "undecodable"
    assert reason(b"XX" + data[2:]) == "undecodable"


@pytest.mark.parametrize("cls", ALL_TYPES)
def test_version_and_type_bytes(cls):
    data = valid_bytes(cls)
    for version in (0, 1, 3, 255):
        assert reason(patched(data, 2, bytes([version]))) == "wrong_version"
    for type_id in (0, 9, 255):
        assert reason(patched(data, 3, bytes([type_id]))) == "wrong_type"
    other = PeerPose if cls is not PeerPose else JointState
    assert reason(data, other) == "wrong_type"
    assert reason(data, (other, Status if cls is not Status else LoopStats)) == "wrong_type"
    assert type(decode(data, (other, cls))) is cls
    # a future version is reported as such even when shorter than this version's header
    assert reason(patched(data, 2, b"\x09")[:10]) == "wrong_version"


@pytest.mark.parametrize("cls", ALL_TYPES)
def test_header_fields_are_checked(cls):
    data = valid_bytes(cls)
    assert reason(patched(data, 5, b"\x01")) == "undecodable"  # reserved header byte
    assert reason(patched(data, 4, b"\x00")) == "undecodable"  # sender length 0
    assert reason(patched(data, 4, b"\x21")) == "undecodable"  # sender length 33
    assert reason(patched(data, 63, b"A")) == "undecodable"  # padding after the sender id
    assert reason(patched(data, 32, b"\xff")) == "undecodable"  # not UTF-8
    assert reason(patched(data, 32, b"\x07")) == "undecodable"  # control character
    assert reason(patched(data, 8, bytes(8))) == "out_of_range"  # seq 0
    assert reason(patched(data, 16, struct.pack("<q", -1))) == "out_of_range"  # tick < 0
    assert decode(patched(data, 16, struct.pack("<q", 2**63 - 1))).tick == 2**63 - 1


def test_binary_body_fields_are_checked():
    js, tc, pp = (valid_bytes(c) for c in (JointState, TorqueCommand, PeerPose))
    assert reason(patched(js, 64, b"\x06")) == "undecodable"  # dof 6 but 7 joints of data
    assert reason(patched(js, 64, b"\x00")) == "out_of_range"  # dof 0
    assert reason(patched(js, 64, b"\x11")) == "out_of_range"  # dof 17
    assert reason(patched(js, 66, b"\x01")) == "undecodable"  # reserved body byte
    assert reason(patched(js, 65, b"\x80")) == "out_of_range"  # undefined flag bit
    assert reason(patched(tc, 65, b"\x00")) == "out_of_range"  # mode 0
    assert reason(patched(tc, 71, b"\x01")) == "undecodable"
    assert reason(patched(pp, 80, b"\x07")) == "out_of_range"  # state 7
    assert reason(patched(pp, 81, b"\x08")) == "out_of_range"  # command bit 3
    assert reason(patched(pp, 87, b"\x01")) == "undecodable"
    nan = struct.pack("<d", float("nan"))
    assert reason(patched(js, 72, nan)) == "non_finite"  # q[0]
    assert reason(patched(pp, 88 + 8 * 6, nan)) == "non_finite"  # eps[3]
    assert reason(patched(pp, 88 + 8 * 6, struct.pack("<d", 0.9))) == "out_of_range"
    assert reason(patched(pp, 88 + 8 * 18, struct.pack("<d", -1e300))) == "out_of_range"


def _json_message(cls, body: bytes, declared: int | None = None) -> bytes:
    head = valid_bytes(cls)[:64]
    return sealed(head + struct.pack("<I", len(body) if declared is None else declared) + body)


JSON_CASES = [
    (b'{"state":3,"text":"","counters":{"x":NaN}}', "non_finite"),
    (b'{"state":3,"text":"","counters":{"x":Infinity}}', "non_finite"),
    (b'{"state":3,"text":"","counters":{"x":1e400}}', "undecodable"),  # a float, not an int
    (b'{"state":3,"text":"","counters":{"x":"1"}}', "undecodable"),
    (b'{"state":3,"text":"","counters":{"x":1.0}}', "undecodable"),
    (b'{"state":3,"text":5}', "undecodable"),
    (b'{"state":3,"state":3}', "undecodable"),  # duplicate key
    (b'{"state":3,"seq":9}', "undecodable"),  # header field in the body
    (b'{"state":3,"extra":1}', "undecodable"),
    (b'{"text":"no state"}', "undecodable"),
    (b'[3, "", {}]', "undecodable"),
    (b'{"state":3', "undecodable"),
    (b'{"state":3,"text":"\xff"}', "undecodable"),  # not UTF-8
    (b"[" * 5000 + b"]" * 5000, "undecodable"),
    (b'{"state":3,"counters":{"x":-1}}', "out_of_range"),
    (b'{"state":99}', "out_of_range"),
]


@pytest.mark.parametrize(("body", "expected"), JSON_CASES)
def test_json_bodies_are_checked(body, expected):
    assert reason(_json_message(Status, body)) == expected


def test_json_framing_and_loop_stats_floats():
    body = b'{"state":3,"text":"","counters":{}}'
    assert decode(_json_message(Status, body)).state is SafetyState.HOLD
    assert reason(_json_message(Status, body, len(body) + 1)) == "undecodable"
    assert reason(_json_message(Status, body, len(body) - 1)) == "undecodable"
    assert reason(_json_message(Status, body, 2**32 - 1)) == "undecodable"
    stats = b'{"ticks":1,"period_p50_us":%s,"period_p99_us":1,"compute_p50_us":1}'
    assert decode(_json_message(LoopStats, stats % b"2")).period_p50_us == 2.0
    assert reason(_json_message(LoopStats, stats % b"NaN")) == "non_finite"
    assert reason(_json_message(LoopStats, stats % b"-Infinity")) == "non_finite"
    assert reason(_json_message(LoopStats, stats % b"1e400")) == "non_finite"
    assert reason(_json_message(LoopStats, stats % b'"2"')) == "undecodable"


def test_input_kinds():
    data = valid_bytes(PeerPose)
    for bad in (None, "TL", 42, [1, 2], data.hex()):
        assert reason(bad) == "undecodable"
    assert reason(b"TL\x01\x03" + bytes(70000)) == "undecodable"
    mutable = bytearray(data)
    msg = decode(mutable)
    assert decode(memoryview(data)) == msg
    assert decode(memoryview(np.frombuffer(data, dtype=np.uint8).reshape(12, 21))) == msg
    mutable[88:96] = struct.pack("<d", 9.0)  # the decoded message must not change
    assert msg.position_m[0] == 0.5


# ------------------------------------------------------------------- model behaviour


def test_messages_are_frozen_and_arrays_read_only():
    msg = JointState(**VALID[JointState])
    with pytest.raises(ValidationError):
        msg.seq = 9
    with pytest.raises(ValueError, match="read-only"):
        msg.q[0] = 1.0
    source = np.zeros(7)
    msg2 = JointState(**dict(VALID[JointState], q=source))
    source[0] = 5.0
    assert msg2.q[0] == 0.0
    with pytest.raises(ValidationError):
        JointState(**dict(VALID[JointState], unknown=1))


def test_equality_and_hash():
    a = PeerPose(**VALID[PeerPose])
    b = decode(encode(a))
    assert a == b and hash(a) == hash(b) and len({a, b}) == 1
    c = PeerPose(**dict(VALID[PeerPose], eps=[0.0, 0.0, 0.8, 0.6]))
    assert a != c
    assert a != JointState(**VALID[JointState])


def test_fast_construct_matches_model_construct():
    msg = decode(valid_bytes(JointState))
    reference = JointState.model_construct(**msg.__dict__)
    assert list(msg.__dict__) == list(reference.__dict__)
    assert all(reference.__dict__[k] is v for k, v in msg.__dict__.items())
    assert msg.model_fields_set == reference.model_fields_set
    assert construct(JointState, dict(msg.__dict__)) == msg
    assert msg.model_dump(mode="json") == JointState(**VALID[JointState]).model_dump(mode="json")


def test_decode_error_carries_a_known_reason():
    err = DecodeError("non_finite", "detail")
    assert err.reason == "non_finite" and isinstance(err, ValueError)
    with pytest.raises(ValueError, match="unknown decode reason"):
        DecodeError("stale")  # a filter reason, not a decode reason


# ------------------------------------------------- the documented layout is the real one

_PROTOCOL_MD = Path(__file__).resolve().parents[2] / "docs" / "protocol.md"


def test_worked_example_of_the_protocol_doc():
    text = _PROTOCOL_MD.read_text(encoding="utf-8")
    example = text.split("## 9. Worked example", 1)[1].split("```", 2)[1]
    dump = bytes.fromhex(
        "".join(line[6:53] for line in example.splitlines() if line[:4].isalnum())
    )
    msg = TorqueCommand(
        sender_id="slave-ctl", seq=42, tick=1000, stamp_ns=123456789, tau=[1.5, -0.25],
        mode=TorqueMode.TORQUE,
    )  # fmt: skip
    assert encode(msg) == dump


def test_documented_offsets_read_a_peer_pose_like_a_third_party_would():
    msg = PeerPose(
        **dict(VALID[PeerPose], wrench=[1, 2, 3, 4, 5, 6], command=5, energy_in_j=2.5)
    )
    data = encode(msg)
    assert len(data) == 252 and struct.unpack_from("<d", data, 240) == (2.5,)
    assert struct.unpack_from("<I", data, 248) == (zlib.crc32(data[:248]),)
    assert data[:4] == b"TL\x02\x03" and data[4] == len(b"slave-ctl")
    assert struct.unpack_from("<QqQ", data, 8) == (5, 10, 1000)
    assert data[32:41] == b"slave-ctl" and data[41:64] == bytes(23)
    assert struct.unpack_from("<QQBB", data, 64) == (4, 900, int(SafetyState.ENGAGED), 5)
    assert struct.unpack_from("<3d", data, 88) == (0.5, 0.0, 0.4)
    assert struct.unpack_from("<4d", data, 112) == (0.0, 0.0, 0.6, 0.8)
    assert struct.unpack_from("<3d", data, 144) == (0.1, 0.0, 0.0)
    assert struct.unpack_from("<3d", data, 168) == (0.0, 0.2, 0.0)
    assert struct.unpack_from("<6d", data, 192) == (1, 2, 3, 4, 5, 6)
    js = encode(JointState(**VALID[JointState]))
    n = 7
    assert len(js) == 124 + 16 * n and js[64] == n
    assert struct.unpack_from("<6d", js, 72 + 16 * n) == (1.0, 2, 3, 0.1, 0.2, 0.3)


def test_codec_benchmark_runs():
    """The codec benchmark (``teleop bench --only codec``) runs (its timings are not asserted)."""
    from services.bench import codec as bench

    results = bench.run(quick=True)
    assert set(results) == {*bench.sample_messages(), "hot_pair"}
    pair = results["hot_pair"]
    packed = sum(results[name]["pack_us"] + results[name]["hot_decode_us"]
                 for name in bench.HOT_PAIR)
    model = sum(results[name]["total_us"] for name in bench.HOT_PAIR)
    assert pair["total_us"] == pytest.approx(packed) and pair["total_us"] > 0
    assert pair["model_total_us"] == pytest.approx(model)
    assert pair["ratio_to_target"] == pytest.approx(pair["total_us"] / 20.0)
