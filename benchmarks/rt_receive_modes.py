"""Paced 1 kHz ping-pong between two processes, per receive mode and Zenoh runtime.

    python benchmarks/rt_receive_modes.py [--pings 3000] [--repeats 2]

Modes: ``indirect`` (a Python callback on zenoh-python's own thread), ``direct`` (the
callback on Zenoh's network thread), ``ring`` (``RingChannel``, taken with ``recv()`` on
the loop thread: what the services' inboxes do). Runtimes: Zenoh's default pools and
``services.transport.config.SINGLE_WORKER_RUNTIME``. Prints RTT p50/p99 and the pinging
process's CPU per round trip (``getrusage``: all its threads). Loopback only, multicast off.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import socket
import subprocess
import sys
import threading
import time

ROLE_ENV = "RT_RECEIVE_MODES_ROLE"


def _session(port: int, listen: bool):
    import zenoh

    conf = zenoh.Config()
    conf.insert_json5("scouting/multicast/enabled", "false")
    key = "listen/endpoints" if listen else "connect/endpoints"
    conf.insert_json5(key, json.dumps([f"tcp/127.0.0.1:{port}"]))
    return zenoh.open(conf)


def _receiver(session, key: str, mode: str):
    import zenoh

    if mode == "ring":
        sub = session.declare_subscriber(key, zenoh.handlers.RingChannel(8))
        return sub, lambda: sub.recv().payload.to_bytes()
    cond, box = threading.Condition(), []

    def callback(sample):
        with cond:
            box.append(sample.payload.to_bytes())
            cond.notify_all()

    handler = zenoh.handlers.Callback(callback, indirect=(mode == "indirect"))
    sub = session.declare_subscriber(key, handler)

    def get():
        with cond:
            cond.wait_for(lambda: box, 1.0)
            return box.pop(0) if box else None
    return sub, get


def _role(mode: str, role: str, port: int, pings: int) -> None:
    import zenoh

    s = _session(port, listen=(role == "ping"))
    me, other = ("ping", "pong") if role == "ping" else ("pong", "ping")
    pub = s.declare_publisher(f"rtmodes{port}/{me}", express=True,
                              priority=zenoh.Priority.REAL_TIME,
                              congestion_control=zenoh.CongestionControl.DROP)
    _sub, get = _receiver(s, f"rtmodes{port}/{other}", mode)
    time.sleep(1.0)
    if role == "pong":
        while True:
            m = get()
            if m is None:
                continue
            if m[:1] == b"x":
                os._exit(0)
            pub.put(m)
    payload, lat = bytes(252), []
    r0, nxt = resource.getrusage(resource.RUSAGE_SELF), time.monotonic_ns()
    for _ in range(pings):
        nxt += 1_000_000
        d = nxt - time.monotonic_ns()
        if d > 0:
            time.sleep(d / 1e9)
        t = time.monotonic_ns()
        pub.put(payload)
        get()
        lat.append(time.monotonic_ns() - t)
    r1 = resource.getrusage(resource.RUSAGE_SELF)
    pub.put(b"x" + payload)
    lat.sort()
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    print(json.dumps({"rtt_p50_us": lat[len(lat) // 2] / 1e3,
                      "rtt_p99_us": lat[int(len(lat) * 0.99)] / 1e3,
                      "cpu_us_per_roundtrip": 1e6 * cpu / pings}), flush=True)
    time.sleep(0.3)
    os._exit(0)


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _pair(mode: str, runtime: str | None, pings: int) -> dict:
    port = _free_port()
    env = dict(os.environ)
    env.pop("ZENOH_RUNTIME", None)
    if runtime:
        env["ZENOH_RUNTIME"] = runtime
    args = [sys.executable, __file__]
    ping = subprocess.Popen(args, env={**env, ROLE_ENV: f"{mode},ping,{port},{pings}"},
                            stdout=subprocess.PIPE, text=True)
    time.sleep(0.3)
    pong = subprocess.Popen(args, env={**env, ROLE_ENV: f"{mode},pong,{port},0"})
    out = ping.communicate(timeout=120)[0]
    pong.wait(timeout=30)
    return json.loads(out.strip().splitlines()[-1])


def main() -> None:
    role = os.environ.get(ROLE_ENV)
    if role:
        mode, who, port, pings = role.split(",")
        _role(mode, who, int(port), int(pings))
        return
    from services.transport.config import SINGLE_WORKER_RUNTIME

    parser = argparse.ArgumentParser()
    parser.add_argument("--pings", type=int, default=3000)
    parser.add_argument("--repeats", type=int, default=2)
    opts = parser.parse_args()
    print(f"{'runtime':14s} {'mode':9s} {'RTT p50':>8s} {'RTT p99':>8s} {'CPU/rt':>8s}")
    for _ in range(opts.repeats):
        for name, runtime in (("zenoh pools", None), ("single worker", SINGLE_WORKER_RUNTIME)):
            for mode in ("indirect", "direct", "ring"):
                r = _pair(mode, runtime, opts.pings)
                print(f"{name:14s} {mode:9s} {r['rtt_p50_us']:8.0f} {r['rtt_p99_us']:8.0f} "
                      f"{r['cpu_us_per_roundtrip']:8.0f}", flush=True)


if __name__ == "__main__":
    main()
