"""What incoming messages cost a Python control loop: the callback thread and the GIL.

The parent is a 1 kHz loop (sleep-paced, like a controller without the spin) whose tick
is one real slave node step (``services.nodes.build.build_slave_control``). A child
process publishes real ``PeerPose`` messages on ``master/pose`` at ``R`` per second; the
parent receives them through the service runtime's :class:`services.procs.runtime.Inbox`
(Zenoh's Python callback thread: bytes, decode, stream filter, mailbox), as the
controllers do, and drains the mailbox every tick. For R in ``--rates`` it reports the
tick's compute time (median, p99), the period error p99, and the parent's CPU per thread.
``--trivial`` replaces the Inbox by a callback that only counts (the cost of waking
Python at all).

    /work/venv/bin/python benchmarks/rt_gil.py [--seconds 3] [--rates 0,1000,2000,4000]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
import uuid

import numpy as np

from services.bench.procstat import CpuSampler
from services.transport.ports import free_port


def _config(prefix: str, listen: list[str], connect: list[str]):
    from services.config import load_config

    return load_config(None, {"transport.prefix": prefix, "transport.listen": listen,
                              "transport.connect": connect})


def _child(prefix: str, endpoint: str) -> None:
    """Publisher: each stdin line ``R SECONDS`` sends R poses/s for SECONDS, then ``OK``."""
    from services.nodes.samples import PoseSample
    from services.transport import Transport
    from services.wire import StreamPublisher, pose_msg
    from teleop_core.control import PoseTwist
    from teleop_core.messages import SafetyState

    cfg = _config(prefix, ["tcp/127.0.0.1:0"], [endpoint])
    with Transport(cfg.transport) as tr:
        pub = StreamPublisher(tr.publisher(tr.key("master", "pose")), f"{cfg.cell}/master")
        pose = PoseTwist(np.array([0.5, 0.0, 0.4]), np.array([0.0, 1.0, 0.0, 0.0]),
                         np.zeros(3), np.zeros(3))
        zero6, tick = np.zeros(6), 0
        pub.wait_matched(10)
        print("OK", flush=True)
        for line in sys.stdin:
            rate, seconds = float(line.split()[0]), float(line.split()[1])
            if rate > 0:
                t_next, end = time.perf_counter(), time.perf_counter() + seconds
                while t_next < end:
                    t_next += 1.0 / rate
                    delay = t_next - time.perf_counter()
                    if delay > 0:
                        time.sleep(delay)
                    tick += 1
                    pub.put(pose_msg(pub, PoseSample(tick, pose, zero6,
                                                     SafetyState.ENGAGED), None))
            else:
                time.sleep(seconds)
            print("OK", flush=True)


def _loop(node, inbox, seconds: float) -> dict:
    from services.nodes.samples import PoseSample
    from sim_hw.slave_site import SLAVE_HOME_Q
    from teleop_core.messages import SafetyState

    q = np.array(SLAVE_HOME_Q, dtype=float)
    qd, w = np.zeros(7), np.zeros(6)
    pose = node.controller.own_state(q, qd)[1]
    n = int(seconds * 1000)
    compute, period = np.empty(n), np.empty(n)
    clock = time.perf_counter_ns
    t_next, last = time.perf_counter(), None
    for k in range(n):
        t_next += 1e-3
        delay = t_next - time.perf_counter()
        if delay > 0:
            time.sleep(delay)
        t0 = clock()
        if inbox is not None:
            inbox.box.drain()
        node.step(k + 1, q, qd, w, PoseSample(k, pose, w, SafetyState.ENGAGED))
        compute[k] = clock() - t0
        period[k] = 0 if last is None else t0 - last
        last = t0
    p = period[1:] / 1e3
    return {"compute_median_us": float(np.median(compute) / 1e3),
            "compute_p99_us": float(np.percentile(compute, 99) / 1e3),
            "period_error_p99_us": float(np.percentile(np.abs(p - 1000.0), 99))}


def measure(seconds: float, rates: list[float], trivial: bool) -> list[dict]:
    from services.nodes import build
    from services.procs.runtime import Inbox
    from services.transport import FifoMailbox, Transport
    from teleop_core.messages import PeerPose, RejectionCounters

    prefix, endpoint = f"gil{uuid.uuid4().hex[:8]}", f"tcp/127.0.0.1:{free_port()}"
    cfg = _config(prefix, [endpoint], [])
    node = build.build_slave_control(cfg)
    rows = []
    with Transport(cfg.transport) as tr:
        if trivial:
            box = FifoMailbox(256)
            count = [0]
            tr.subscribe(tr.key("master", "pose"), lambda payload: count.__setitem__(
                0, count[0] + 1))
            inbox = type("I", (), {"box": box})()
        else:
            inbox = Inbox(PeerPose, RejectionCounters(), fifo=True,
                          expected_sender=f"{cfg.cell}/master")
            tr.subscribe(tr.key("master", "pose"), inbox)
        child = subprocess.Popen([sys.executable, __file__, "--child", prefix, endpoint],
                                 stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        try:
            while child.stdout.readline().strip() != "OK":
                pass
            for rate in rates:
                child.stdin.write(f"{rate} {seconds + 0.5}\n")
                child.stdin.flush()
                time.sleep(0.25)
                sampler = CpuSampler({"receiver": os.getpid(), "sender": child.pid})
                sampler.start()
                row = _loop(node, inbox, seconds)
                sampler.stop()
                child.stdout.readline()
                rows.append({"rate_per_s": rate, **row, "cpu": sampler.cores()})
        finally:
            child.stdin.close()
            child.wait(timeout=10)
    node.dynamics.close()
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--rates", default="0,1000,2000,4000")
    parser.add_argument("--trivial", action="store_true")
    parser.add_argument("--child", nargs=2, help=argparse.SUPPRESS)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    if args.child:
        _child(*args.child)
        return
    rows = measure(args.seconds, [float(r) for r in args.rates.split(",")], args.trivial)
    if args.json:
        print(json.dumps(rows, indent=2))
        return
    what = "trivial callback" if args.trivial else "Inbox (decode + filter + mailbox)"
    print(f"1 kHz loop of one slave node step; incoming PeerPose via {what}:")
    for r in rows:
        cpu = r["cpu"]["receiver"]
        parts = ", ".join(f"{t} {c:.3f}" for t, c in cpu.items() if t != "total")
        print(f"  R={r['rate_per_s']:6.0f}/s  compute median {r['compute_median_us']:6.1f} "
              f"p99 {r['compute_p99_us']:6.1f} µs, period error p99 "
              f"{r['period_error_p99_us']:6.1f} µs; receiver cores {cpu['total']:.3f} "
              f"({parts}); sender {r['cpu']['sender']['total']:.3f}")


if __name__ == "__main__":
    main()
