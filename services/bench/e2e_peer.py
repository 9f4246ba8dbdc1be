"""The slave side of the end-to-end latency benchmark (``python -m services.bench.e2e_peer``).

Runs the slave controller's real receive → compute → send path, triggered by each master
pose: the service runtime's inbox (Zenoh callback → :func:`teleop_wire.receive`:
decode, stream filter, counters → mailbox), :func:`services.wire.sample_of`, the
:class:`~services.nodes.SlaveControlNode` step (safety machine, gravity model, law, limits),
:func:`services.wire.torque_msg` + encode + ``put`` on ``slave/hw/torque_cmd`` (control QoS),
then the slave's own pose. The joint state is the slave's home configuration at rest (no
slave-hw process: the hardware loop is not on the measured path).

Per message it records monotonic-clock stamps (same host as the master side, so the
master's ``stamp_ns`` is comparable): received (after decode and filter), taken by the loop,
node stepped, torque encoded, torque put. ``READY`` on stdout when the torque publisher is
matched; on stdin EOF it prints one JSON line ``{"rows": [...], "rejected": {...}}`` and exits.
"""

from __future__ import annotations

import json
import sys
import threading
import time

import numpy as np

from services.nodes import build
from services.procs.runtime import ServiceRuntime
from services.wire import StreamPublisher, pose_msg, sample_of, torque_msg
from sim_hw.slave_site import SLAVE_HOME_Q
from teleop_config.cell import load_config
from teleop_wire import PeerPose, encode

__all__ = ["main"]

#: Columns of a row, all ints (stamps in monotonic ns).
COLUMNS = ("tick", "stamp_ns", "rx_ns", "take_ns", "step_ns", "put_ns", "state", "encoded_ns")


def _serve(rt: ServiceRuntime, node, inbox, torque, pose_pub) -> list[tuple[int, ...]]:
    """``torque``: (StreamPublisher, its Publisher): ``StreamPublisher.put`` is ``encode``
    then ``Publisher.put``; done in two steps here to stamp between them."""
    torque_pub, torque_raw = torque
    q = np.array(SLAVE_HOME_Q, dtype=float)
    qd, wrench = np.zeros_like(q), np.zeros(6)
    clock = time.monotonic_ns
    rows = []
    while not rt.stop.is_set():
        if not inbox.wait(0.1):
            continue
        items = inbox.drain()
        if not items:
            continue
        take = clock()
        rx_ns, msg, _ = items[-1]
        tick = msg.tick + 1  # the pose of tick k is used at tick k + 1 (delay ≥ 1 tick)
        out = node.step(tick, q, qd, wrench, sample_of(msg))
        step = clock()
        payload = encode(torque_msg(torque_pub, tick, out.tau))
        encoded = clock()
        torque_raw.put(payload)
        put = clock()
        pose_pub.put(pose_msg(pose_pub, out.pose_out, msg))
        rows.append((msg.tick, msg.stamp_ns, rx_ns, take, step, put, int(out.decision.state),
                     encoded))
    return rows


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    config = load_config(argv[0])
    rt = ServiceRuntime(config, "slave")
    node = build.build_slave_control(config)
    inbox = rt.inbox("master", "pose", PeerPose, fifo=True, sender="master")
    torque_raw = rt.transport.publisher(rt.transport.key("slave", "hw/torque_cmd"))
    torque_pub = StreamPublisher(torque_raw, rt.sender_id)
    pose_pub = rt.publisher("slave", "pose")
    try:
        if not torque_pub.wait_matched(config.run.startup_timeout_s):
            print("torque_cmd subscriber never matched", file=sys.stderr)
            return 1
        threading.Thread(target=lambda: (sys.stdin.read(), rt.stop.set()), daemon=True).start()
        print("READY", flush=True)
        rows = _serve(rt, node, inbox, (torque_pub, torque_raw), pose_pub)
        print(json.dumps({"rows": rows, "rejected": rt.counters.snapshot()}), flush=True)
    finally:
        node.dynamics.close()
        rt.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
