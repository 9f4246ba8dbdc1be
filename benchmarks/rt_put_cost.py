"""Cost of ``put`` at 1 kHz: in the caller, and in CPU of the publishing and receiving
processes, express or not, with and without a remote subscriber.

The parent publishes 200-byte payloads at 1 kHz (sleep-paced) for ``--seconds`` on a key
with priority REAL_TIME and congestion control DROP (our control QoS), once per variant:

- ``express`` on (our control streams) or off (Zenoh batches);
- no subscriber anywhere, or a child process subscribed with a Python callback that takes
  the payload's bytes (the least any of our subscribers does).

It reports the time ``put`` takes in the caller (median, p99) and the CPU cores (CPU
seconds per wall second, per thread, from ``/proc``) of both processes. Then a burst of
back-to-back puts, for the per-call cost without pacing.

``--unix`` links the two processes over a Unix socket (``unixsock-stream``) instead of TCP
on loopback.

    /work/venv/bin/python benchmarks/rt_put_cost.py [--seconds 3] [--unix] [--json]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
import uuid

import numpy as np
import zenoh

from services.bench.procstat import CpuSampler
from services.bench.zenoh_raw import open_session
from services.transport.ports import free_port

PAYLOAD = bytes(200)


def _child(endpoint: str) -> None:
    """Subscriber process: ``sub KEY`` / ``unsub`` lines on stdin, ``OK`` after each."""
    session = open_session([], [endpoint])
    sub = None
    received = [0]

    def on_sample(sample: zenoh.Sample) -> None:
        sample.payload.to_bytes()
        received[0] += 1

    print("OK", flush=True)
    for line in sys.stdin:
        cmd = line.split()
        if cmd[0] == "sub":
            sub = session.declare_subscriber(cmd[1], on_sample)
        elif cmd[0] == "unsub" and sub is not None:
            sub.undeclare()
            sub = None
        print(f"OK {received[0]}", flush=True)
    session.close()


def _ask(child: subprocess.Popen, line: str) -> str:
    child.stdin.write(line + "\n")
    child.stdin.flush()
    return child.stdout.readline().strip()


def _paced(pub, seconds: float) -> np.ndarray:
    n = int(seconds * 1000)
    out = np.empty(n)
    clock = time.perf_counter_ns
    t_next = time.perf_counter()
    for i in range(n):
        t_next += 1e-3
        delay = t_next - time.perf_counter()
        if delay > 0:
            time.sleep(delay)
        t0 = clock()
        pub.put(PAYLOAD)
        out[i] = clock() - t0
    return out / 1e3


def _burst(pub, n: int = 20000) -> float:
    t0 = time.perf_counter_ns()
    for _ in range(n):
        pub.put(PAYLOAD)
    return (time.perf_counter_ns() - t0) / 1e3 / n


def measure(seconds: float, unix: bool = False) -> list[dict]:
    if unix:
        endpoint = f"unixsock-stream//tmp/rt_put_{uuid.uuid4().hex[:8]}.sock"
    else:
        endpoint = f"tcp/127.0.0.1:{free_port()}"
    session = open_session([endpoint], [])
    child = subprocess.Popen([sys.executable, __file__, "--child", endpoint],
                             stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    rows = []
    try:
        child.stdout.readline()
        time.sleep(1.0)  # the link is up
        for subscribed in (False, True):
            for express in (True, False):
                key = f"put{uuid.uuid4().hex[:8]}/x"
                pub = session.declare_publisher(
                    key, priority=zenoh.Priority.REAL_TIME, express=express,
                    congestion_control=zenoh.CongestionControl.DROP)
                if subscribed:
                    _ask(child, f"sub {key}")
                    deadline = time.monotonic() + 5
                    while not pub.matching_status.matching and time.monotonic() < deadline:
                        time.sleep(0.01)
                sampler = CpuSampler({"publisher": __import__("os").getpid(),
                                      "subscriber": child.pid})
                sampler.start()
                put_us = _paced(pub, seconds)
                sampler.stop()
                burst = _burst(pub)
                got = _ask(child, "unsub")
                rows.append({"subscriber": subscribed, "express": express,
                             "put_median_us": float(np.median(put_us)),
                             "put_p99_us": float(np.percentile(put_us, 99)),
                             "burst_put_us": burst, "cpu": sampler.cores(),
                             "child": got})
                pub.undeclare()
    finally:
        child.stdin.close()
        child.wait(timeout=10)
        session.close()
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--unix", action="store_true", help="Unix socket instead of TCP")
    parser.add_argument("--child", help=argparse.SUPPRESS)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    if args.child:
        _child(args.child)
        return
    rows = measure(args.seconds, args.unix)
    if args.json:
        print(json.dumps(rows, indent=2))
        return
    link = "Unix socket" if args.unix else "TCP loopback"
    print(f"{link}, 200 B at 1 kHz, priority REAL_TIME, DROP; put time in the caller (µs) and CPU "
          "cores of each process (per thread):")
    for r in rows:
        print(f"subscriber={'yes' if r['subscriber'] else 'no ':3s} express={r['express']!s:5s} "
              f"put median {r['put_median_us']:.1f} p99 {r['put_p99_us']:.1f} µs, "
              f"burst {r['burst_put_us']:.1f} µs/put")
        for name, threads in r["cpu"].items():
            parts = ", ".join(f"{t} {c:.3f}" for t, c in threads.items() if t != "total")
            print(f"    {name:10s} total {threads['total']:.3f}  {parts}")


if __name__ == "__main__":
    main()
