"""docs/protocol.md and the bytes agree: a decoder written from the document alone
(this file imports nothing of ``teleop_wire`` nor ``services.telemetry``) decodes
every sample of a captured real run, lockstep (all streams on Zenoh) and realtime (the site
clock; the site-local pair is on the site link there).

Sections used: §1 (streams and their types), §2b (CRC-32 trailer), §3 (header), §4
(JointState, TorqueCommand, PeerPose), §5 (JSON bodies; SiteClock keys), §6 (enum values),
§1 "Telemetry batches" (type 9).
"""

from __future__ import annotations

import json
import math
import struct
import zlib

import pytest

from services.orchestrator import run_cell
from services.transport import Transport, ZenohConfig
from teleop_config.cell import load_config
from tests.support.configs import unique_prefix

HEADER = struct.Struct("<2sBBB3sQqQ32s")  # §3: 64 bytes
STREAM_TYPES = {"hw/joint_state": 1, "hw/torque_cmd": 2, "pose": 3, "clock": 6}  # §1
ESTOP_TYPES = {"operator": 7, "master": 8, "slave": 8}  # §1: the estop stream, by side
ESTOP_KEYS = {7: {"press", "latch", "reason"},  # §5
              8: {"latched", "latch", "at_rest", "speed_rad_per_s", "refused"}}
SAFETY_STATES = range(0, 7)  # §6: INIT .. ESTOP
TORQUE_MODES = (1, 2, 3, 4)  # §6: TORQUE, DAMP, ESTOP, IMPEDANCE (0 is not a mode)
JOINT_STATE_FLAG_BITS = 0b11111  # §6: WRENCH_VALID, AT_JOINT_LIMIT, FAULT, CLUTCH, ESTOP
PEER_COMMAND_BITS = 0b111  # §6: ENGAGE_REQUEST, CLUTCH, ESTOP_REQUEST
TYPE_TELEMETRY = 9  # §1, "Telemetry batches"


def _floats(buf: bytes, offset: int, count: int) -> list[float]:
    values = list(struct.unpack_from(f"<{count}d", buf, offset))
    assert all(math.isfinite(v) for v in values)
    return values


def decode_message(buf: bytes) -> dict:
    """One message, as §2b-§5 describe it."""
    body, (crc,) = buf[:-4], struct.unpack_from("<I", buf, len(buf) - 4)
    assert zlib.crc32(body) == crc  # §2b
    magic, version, type_id, slen, reserved, seq, tick, stamp, sid = HEADER.unpack_from(body)
    assert (magic, version, reserved) == (b"TL", 2, bytes(3))
    assert slen in range(1, 33) and sid[slen:] == bytes(32 - slen)
    msg = {"type": type_id, "seq": seq, "tick": tick, "stamp_ns": stamp,
           "sender": sid[:slen].decode("utf-8")}
    assert seq >= 1 and tick >= 0
    if type_id in (1, 2):  # §4.1, §4.2
        dof, byte, rest = struct.unpack_from("<BB6s", body, 64)
        assert dof in range(1, 17) and rest == bytes(6)
        if type_id == 1:
            assert len(body) == 120 + 16 * dof and byte & ~JOINT_STATE_FLAG_BITS == 0
            values = _floats(body, 72, 2 * dof + 6)
            msg.update(q=values[:dof], qd=values[dof:2 * dof], wrench=values[2 * dof:])
        else:
            held = byte == 4  # IMPEDANCE: q_ref, qd_ref and the two 6 × n factors follow
            assert len(body) == 72 + 8 * dof * (15 if held else 1) and byte in TORQUE_MODES
            msg.update(tau=_floats(body, 72, dof))
            if held:
                msg.update(q_ref=_floats(body, 72 + 8 * dof, dof),
                           qd_ref=_floats(body, 72 + 16 * dof, dof),
                           stiffness=_floats(body, 72 + 24 * dof, 6 * dof),
                           damping=_floats(body, 72 + 72 * dof, 6 * dof))
    elif type_id == 3:  # §4.3
        assert len(body) == 248
        echo_seq, echo_stamp, state, command, rest = struct.unpack_from("<QQBB6s", body, 64)
        assert rest == bytes(6) and state in SAFETY_STATES and command & ~PEER_COMMAND_BITS == 0
        assert echo_seq != 0 or echo_stamp == 0
        values = _floats(body, 88, 20)
        eps = values[3:7]
        assert abs(math.sqrt(sum(e * e for e in eps)) - 1.0) <= 1e-3 and values[19] >= 0.0
        msg.update(position_m=values[0:3], eps=eps, state=state, echo_seq=echo_seq)
    elif type_id in (4, 5, 6, 7, 8):  # §5
        (n,) = struct.unpack_from("<I", body, 64)
        assert len(body) == 68 + n
        obj = json.loads(body[68:].decode("utf-8"))
        assert isinstance(obj, dict)
        if type_id == 6:
            assert {"epoch_unix_ns", "period_ns"} <= set(obj), obj
        if type_id in ESTOP_KEYS:
            assert set(obj) <= ESTOP_KEYS[type_id] and "latch" in obj, obj
            assert obj["latch"] == "" or int(obj["latch"], 16) in range(16**16)
        msg["body"] = obj
    else:
        raise AssertionError(f"type {type_id} is not in protocol.md")
    return msg


def decode_telemetry(buf: bytes) -> dict:
    """A telemetry batch (protocol.md §1, "Telemetry batches"): the header of §3 (type 9),
    a JSON header, the arrays, the trailer of §2b."""
    body, (crc,) = buf[:-4], struct.unpack_from("<I", buf, len(buf) - 4)
    assert zlib.crc32(body) == crc
    magic, version, type_id, slen, reserved, seq, tick, _stamp, sid = HEADER.unpack_from(body)
    assert (magic, version, type_id, reserved) == (b"TL", 2, TYPE_TELEMETRY, bytes(3))
    assert seq >= 1 and tick >= 0 and slen in range(1, 33)
    (h,) = struct.unpack_from("<I", body, 64)
    header = json.loads(body[68:68 + h])
    offset, n = 68 + h, header["n"]
    sizes = {"float64": 8, "int64": 8, "int8": 1}
    for _name, dtype, shape in header["fields"]:
        offset += n * math.prod(shape) * sizes[dtype]
    assert offset == len(body)  # nothing after the arrays
    return {**header, "sender": sid[:slen].decode("utf-8"), "seq": seq, "tick": tick}


def _capture(clock: str, ticks: int, site_link: str) -> list[tuple[str, bytes]]:
    prefix = unique_prefix()
    cfg = load_config(overrides={"run.clock": clock, "run.max_ticks": ticks,
                                 "transport.prefix": prefix,
                                 "transport.site_link": site_link}, environ={})
    samples: list[tuple[str, bytes]] = []
    taps: list[Transport] = []

    def tap(hub: str) -> None:  # before the services have started
        tr = Transport(ZenohConfig(prefix=prefix, connect=[hub], listen=[])).open()
        tr.subscribe(f"{prefix}/**", samples.append, with_key=True)
        taps.append(tr)

    try:
        run = run_cell(cfg, timeout_s=120.0, on_start=tap)
    finally:
        for tr in taps:
            tr.close()
    assert run.ok, run.exit_codes
    return [(key.removeprefix(f"{prefix}/{cfg.cell}/"), payload) for key, payload in samples]


# Lockstep with every stream on Zenoh (a site's hardware and controller on two machines);
# realtime as the default cell runs it (the site-local streams on the site link).
@pytest.mark.parametrize("clock, ticks, site_link", [("sim", 300, "zenoh"),
                                                     ("realtime", 600, "unix")])
@pytest.mark.slow
def test_every_captured_sample_decodes_as_the_document_says(clock, ticks, site_link):
    samples = _capture(clock, ticks, site_link)
    seen: dict[str, int] = {}
    batches: dict[str, list[int]] = {}
    pose_seqs: dict[str, list[int]] = {}
    for key, payload in samples:
        side, stream = key.split("/", 1)
        if stream.startswith("telemetry/"):
            header = decode_telemetry(payload)
            service = stream.removeprefix("telemetry/")
            assert header["service"] == service and header["sender"].endswith("/" + service)
            batches.setdefault(service, []).append(header["seq"])
            seen["telemetry"] = seen.get("telemetry", 0) + 1
            continue
        msg = decode_message(payload)
        expected_type = ESTOP_TYPES[side] if stream == "estop" else STREAM_TYPES[stream]
        assert msg["type"] == expected_type, key
        assert msg["sender"].split("/")[-1].startswith(side)
        seen[stream] = seen.get(stream, 0) + 1
        if stream == "pose":
            pose_seqs.setdefault(side, []).append(msg["seq"])
    expected = {"pose", "telemetry", "estop"} | (
        {"hw/joint_state", "hw/torque_cmd"} if clock == "sim" else {"clock"})
    assert expected <= set(seen), seen
    assert set(pose_seqs) == {"master", "slave"}
    for side, seqs in pose_seqs.items():  # §3: +1 per message (DROP may lose some)
        assert seqs == sorted(set(seqs)), side
    if clock == "sim":  # lockstep: one pose per side and tick, all captured (the tap
        assert seen["pose"] >= ticks  # joined before the services started)
    for service, seqs in batches.items():  # §1: each service numbers its batches from 1
        assert seqs == list(range(seqs[0], seqs[0] + len(seqs))), (service, seqs)
