"""End-to-end latency through the stack: master pose published → slave torque written.

Two processes on one host, so that one monotonic clock (``CLOCK_MONOTONIC`` is system-wide)
timestamps both ends. This process plays the master: at 1 kHz it builds a ``PeerPose`` with
:func:`services.wire.pose_msg` (stamped in its header), encodes it and puts it on
``master/pose`` through our :class:`~services.transport.Transport` (control QoS). The peer,
:mod:`services.bench.e2e_peer`, runs the slave controller's real path (decode, filter, node
step, encode, put on ``slave/hw/torque_cmd``) and stamps each stage.

Reported apart, each against raw zenoh-python's one-way time of the same run (half its
round trip p50, paced at 1 kHz, indirect callback, :mod:`services.bench.zenoh_raw`):

- ``e2e_network_hop``: pose stamped at the master → decoded, filtered and usable in the
  slave's inbox (our encode, put, Zenoh, receive path, decode); target ≤ 1.3 × raw one way;
- ``e2e_slave_compute``: the slave's work once the pose is in its inbox — wake-up, node
  step, torque build, encode and put; target ≤ 150 µs (the per-service budget of a tick).

Neither includes the wait for the slave loop's next tick (sampling, not transport): the whole
pose → torque put in the running cell is ``realtime_pose_to_torque``
(:mod:`services.bench.realtime`). The round trip seen here (pose stamped → torque received
back) is reported too.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import threading
import time
import uuid
from pathlib import Path

import numpy as np

from services.bench.result import entry, percentiles_us
from services.nodes import build
from services.nodes.samples import PoseSample
from services.transport import Transport, ZenohConfig
from services.transport.ports import free_port
from services.wire import StreamPublisher, pose_msg
from sim_hw.slave_site import SLAVE_HOME_Q
from teleop_config.cell import load_config
from teleop_wire import SafetyState, decode

__all__ = ["COMPUTE_TARGET_US", "HOP_TARGET_FACTOR", "bench", "measure"]

HOP_TARGET_FACTOR = 1.3
COMPUTE_TARGET_US = 150.0
WARMUP = 500  # the slave engages and ramps up over the first few hundred poses
_TIMEOUT_S = 30.0


def _slave_home_pose(config):
    node = build.build_slave_control(config)
    q = np.array(SLAVE_HOME_Q, dtype=float)
    try:
        return node.controller.own_state(q, np.zeros_like(q))[1]
    finally:
        node.dynamics.close()


def _spawn_peer(config, hub: str, tmp: str) -> subprocess.Popen:
    transport = config.transport.model_copy(update={
        "mode": "peer", "connect": [hub], "listen": ["tcp/127.0.0.1:0"]})
    path = Path(tmp) / "peer.json"
    path.write_text(json.dumps(config.model_copy(update={"transport": transport})
                               .model_dump(mode="json")))
    return subprocess.Popen([sys.executable, "-m", "services.bench.e2e_peer", str(path)],
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)


def _ready(peer: subprocess.Popen) -> bool:
    """Until the peer prints READY (pybullet prints its own lines first); False if it dies
    or takes longer than the timeout."""
    timer = threading.Timer(_TIMEOUT_S, peer.kill)
    timer.start()
    try:
        for line in peer.stdout:
            if line.strip() == "READY":
                return True
        return False
    finally:
        timer.cancel()


def _pace(pub: StreamPublisher, pose, n: int, start: int, period_s: float) -> None:
    zero6 = np.zeros(6)
    t_next = time.perf_counter()
    for i in range(start, start + n):
        t_next += period_s
        delay = t_next - time.perf_counter()
        if delay > 0:
            time.sleep(delay)
        pub.put(pose_msg(pub, PoseSample(i, pose, zero6, SafetyState.ENGAGED), None))


def measure(n: int, period_s: float = 1e-3) -> dict:
    """Stage stamps of ``n`` poses (after ``WARMUP``) sent every ``period_s``."""
    config = load_config(None, {"transport.prefix": f"bench{uuid.uuid4().hex[:10]}",
                                "run.clock": "realtime"})  # the realtime receive path
    hub = f"tcp/127.0.0.1:{free_port()}"
    pose = _slave_home_pose(config)
    back: dict[int, int] = {}

    def on_torque(payload: bytes) -> None:
        back[decode(payload).tick - 1] = time.monotonic_ns()

    own = config.transport.model_copy(update={"listen": [hub], "connect": []})
    with Transport(ZenohConfig.model_validate(own.model_dump())) as tr, \
            tempfile.TemporaryDirectory(prefix="teleop-bench-") as tmp:
        tr.subscribe(tr.key("slave", "hw/torque_cmd"), on_torque)
        pub = StreamPublisher(tr.publisher(tr.key("master", "pose")), f"{config.cell}/master")
        peer = _spawn_peer(config, hub, tmp)
        try:
            if not _ready(peer) or not pub.wait_matched(_TIMEOUT_S):
                raise RuntimeError("the slave peer did not start")
            _pace(pub, pose, WARMUP + n, 0, period_s)
            time.sleep(0.05)  # the last torques travel back
            out, _ = peer.communicate("", timeout=_TIMEOUT_S)
        finally:
            if peer.poll() is None:
                peer.kill()
                peer.wait()
    report = json.loads(out.strip().splitlines()[-1])
    rows = np.array([r for r in report["rows"] if r[0] >= WARMUP], dtype=np.int64)
    if rows.size == 0:
        raise RuntimeError("no poses reached the slave peer")
    rtt = [back[int(t)] - int(s) for t, s in rows[:, :2] if int(t) in back]
    return {"rows": rows, "round_trip_ns": rtt, "sent": n, "rejected": report["rejected"],
            "engaged": bool(np.all(rows[:, 6] == int(SafetyState.ENGAGED)))}


def _raw_paced_p50_us(quick: bool, context: dict) -> float:
    raw = context.get("zenoh_raw")
    if raw is None or "indirect" not in raw:
        from services.bench import zenoh_raw

        raw = zenoh_raw.run(quick, modes=("indirect",))
        context["zenoh_raw_for_e2e"] = raw
    return float(raw["indirect"]["paced_1khz"]["p50_us"])


def bench(quick: bool, context: dict) -> dict[str, dict]:
    """``{"e2e_network_hop": entry, "e2e_slave_compute": entry}`` for
    :func:`services.bench.run_all`."""
    res = measure(1000 if quick else 5000)
    raw_p50 = _raw_paced_p50_us(quick, context)
    rows = res["rows"]
    stamp, rx, take, step, put, encoded = (rows[:, i] for i in (1, 2, 3, 4, 5, 7))
    stages = {
        "one_way": put - stamp,
        "send_transit_decode": rx - stamp,
        "wakeup": take - rx,
        "node_step": step - take,
        "encode_put": put - step,
        "torque_build_encode": encoded - step,
        "torque_put": put - encoded,
        "one_way_without_node_step": (put - stamp) - (step - take),
        "slave_compute": put - rx,
        "round_trip": res["round_trip_ns"],
    }
    figures: dict[str, float | int | bool] = {
        "poses_sent": res["sent"], "poses_used": len(rows),
        "slave_engaged_throughout": res["engaged"],
        "rejected": int(sum(res["rejected"].values())),
    }
    for name, values in stages.items():
        stats = percentiles_us(values)
        figures[f"{name}_p50_us"] = stats["median_us"]
        figures[f"{name}_p99_us"] = stats["p99_us"]
    figures["raw_zenoh_rtt_paced_p50_us"] = raw_p50
    figures["raw_zenoh_half_rtt_p50_us"] = raw_p50 / 2
    command = "teleop bench --only e2e"
    return {
        "e2e_network_hop": entry(
            figures, "send_transit_decode_p50_us", HOP_TARGET_FACTOR * raw_p50 / 2, "µs",
            command, note="master pose stamped -> decoded and filtered in the slave's inbox, "
                          "1 kHz, one host's monotonic clock; target 1.3 x raw Zenoh's one way "
                          "(half its paced RTT p50) of this run"),
        "e2e_slave_compute": entry(
            {k: figures[k] for k in figures if not k.startswith(("send_", "round_", "raw_"))},
            "slave_compute_p50_us", COMPUTE_TARGET_US, "µs", command,
            note="pose in the inbox -> torque put: wake-up, node step, torque encode and put"),
    }
