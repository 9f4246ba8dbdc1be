"""Benchmark of the message codec: median µs of encode and decode per message type.

Target (docs/protocol.md): encode + decode of a PeerPose and of a 7-dof JointState take
<= 20 µs median together (so each message alone is well under 20 µs), as the loops do it:
packed straight from the values (:mod:`teleop_wire.packers`) and decoded by the compiled
checks (:class:`teleop_kernels.wire.HotDecoder`); ``encode`` of a model and ``decode`` are
reported beside it. ``teleop bench --only codec``, or :func:`run`, which returns the
figures as a dict.

Each sample times a batch of calls with ``time.perf_counter_ns`` and divides by the batch
size (a single call is too short to time alone); the median is over samples.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable

import numpy as np

from services.bench.result import entry
from teleop_kernels.wire import HotDecoder
from teleop_wire import (
    JointState,
    LoopStats,
    PeerCommand,
    PeerPose,
    SafetyState,
    Status,
    TorqueCommand,
    TorqueMode,
    decode,
    encode,
)
from teleop_wire.packers import JointStatePacker, PeerPosePacker

__all__ = ["HOT_PAIR", "TARGET_US", "bench", "median_us", "run", "sample_messages"]

TARGET_US = 20.0
HOT_PAIR = ("PeerPose", "JointState7")


def sample_messages() -> dict[str, object]:
    """One representative message of each type (7-dof slave, realistic values)."""
    header = {"sender_id": "slave-ctl", "seq": 123456, "tick": 98765, "stamp_ns": 10**15}
    q = np.linspace(-1.2, 1.2, 7)
    return {
        "JointState7": JointState(**header, q=q, qd=0.1 * q, wrench=[1, -2, 3, 0.1, 0.2, -0.3]),
        "TorqueCommand7": TorqueCommand(**header, tau=5 * q, mode=TorqueMode.TORQUE),
        "PeerPose": PeerPose(
            **header,
            position_m=[0.5, -0.1, 0.4],
            eps=[0.0, 0.6, 0.0, 0.8],
            linear_velocity_m_per_s=[0.01, 0.02, -0.03],
            angular_velocity_rad_per_s=[0.1, -0.2, 0.3],
            wrench=[1.0, 2.0, -3.0, 0.1, 0.0, 0.2],
            echo_seq=123450,
            echo_stamp_ns=10**15 - 2_000_000,
            state=SafetyState.ENGAGED,
            command=PeerCommand.NONE,
        ),
        "Status": Status(
            **header, state=SafetyState.HOLD, text="peer stale", counters={"stale": 3}
        ),
        "LoopStats": LoopStats(
            **header,
            ticks=98765,
            period_p50_us=1000.2,
            period_p99_us=1090.0,
            compute_p50_us=85.0,
            compute_p99_us=140.0,
            deadline_misses=2,
            rejected={"stale": 3, "duplicate": 1},
        ),
    }


def median_us(fn: Callable[[], object], samples: int, batch: int) -> float:
    """Median over ``samples`` batches of the per-call time of ``fn``, in µs."""
    for _ in range(batch):  # warm-up
        fn()
    clock = time.perf_counter_ns
    per_call = []
    for _ in range(samples):
        start = clock()
        for _ in range(batch):
            fn()
        per_call.append((clock() - start) / batch)
    return statistics.median(per_call) / 1e3


def run(quick: bool = False) -> dict:
    """Median µs per message type; ``quick`` uses fewer repetitions (for smoke tests).

    Returns ``{name: {"encode_us", "decode_us", "total_us", "ratio_to_target", "bytes",
    "construct_us"}, ..., "hot_pair": {...}}`` where ``hot_pair`` sums PeerPose and
    JointState7 and ``construct_us`` is the cost of building the message with pydantic
    validation (what a publisher pays; not part of the target).
    """
    samples, batch = (30, 50) if quick else (300, 200)
    results: dict[str, dict] = {}
    for name, msg in sample_messages().items():
        data = encode(msg)
        if decode(data) != msg:
            raise RuntimeError(f"codec round trip changed {name}")
        enc = median_us(lambda m=msg: encode(m), samples, batch)
        dec = median_us(lambda d=data: decode(d), samples, batch)
        cls, fields = type(msg), dict(msg.__dict__)
        build = median_us(lambda c=cls, f=fields: c(**f), samples, batch // 4)
        results[name] = {
            "encode_us": enc,
            "decode_us": dec,
            "total_us": enc + dec,
            "ratio_to_target": (enc + dec) / TARGET_US,
            "bytes": len(data),
            "construct_us": build,
        }
    messages = sample_messages()
    for name, pack in _packed(messages).items():
        row = results[name]
        row["pack_us"] = median_us(pack, samples, batch)
        data, hot = encode(messages[name]), HotDecoder(type(messages[name]), "slave-ctl")
        if hot(data) != messages[name]:
            raise RuntimeError(f"the compiled checks do not decode {name} as decode does")
        row["hot_decode_us"] = median_us(lambda d=data, h=hot: h(d), samples, batch)
        row["packed_total_us"] = row["pack_us"] + row["hot_decode_us"]
    total = sum(results[name]["packed_total_us"] for name in HOT_PAIR)
    results["hot_pair"] = {
        "total_us": total,
        "model_total_us": sum(results[name]["total_us"] for name in HOT_PAIR),
        "ratio_to_target": total / TARGET_US,
        "target_us": TARGET_US,
    }
    return results


def _packed(messages: dict) -> dict[str, Callable[[], bytes]]:
    """The loops' encoders of the hot pair, checked to give ``encode``'s bytes."""
    js, pp = messages["JointState7"], messages["PeerPose"]
    jsp, ppp = JointStatePacker(js.sender_id, js.dof), PeerPosePacker(pp.sender_id)
    out = {
        "JointState7": lambda: jsp.pack(js.seq, js.tick, js.stamp_ns, js.q, js.qd, js.wrench,
                                        int(js.flags)),
        "PeerPose": lambda: ppp.pack(pp.seq, pp.tick, pp.stamp_ns, pp.position_m, pp.eps,
                                     pp.linear_velocity_m_per_s, pp.angular_velocity_rad_per_s,
                                     pp.wrench, pp.energy_in_j, pp.echo_seq, pp.echo_stamp_ns,
                                     int(pp.state), int(pp.command)),
    }
    for name, pack in out.items():
        if pack() != encode(messages[name]):
            raise RuntimeError(f"the packer of {name} does not give encode's bytes")
    return out


def bench(quick: bool, context: dict) -> dict[str, dict]:
    """``{"codec": entry}`` for :func:`services.bench.run_all`."""
    res = run(quick)
    figures: dict[str, float] = {
        "hot_pair_pack_decode_us": res["hot_pair"]["total_us"],
        "hot_pair_model_encode_decode_us": res["hot_pair"]["model_total_us"]}
    for name, row in res.items():
        if name != "hot_pair":
            figures[f"{name}_encode_decode_us"] = row["total_us"]
    figures["worst_single_message_us"] = max(
        row["total_us"] for name, row in res.items() if name != "hot_pair"
    )
    figures["PeerPose_construct_validated_us"] = res["PeerPose"]["construct_us"]
    for name in HOT_PAIR:
        figures[f"{name}_pack_us"] = res[name]["pack_us"]
        figures[f"{name}_hot_decode_us"] = res[name]["hot_decode_us"]
        figures[f"{name}_decode_us"] = res[name]["decode_us"]
    return {"codec": entry(
        figures, "hot_pair_pack_decode_us", TARGET_US, "µs",
        "teleop bench --only codec",
        note="median of batches; PeerPose + JointState7 packed and decoded as the loops do "
             "(packers, compiled checks), together; model encode + decode beside it",
    )}

