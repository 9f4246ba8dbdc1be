"""Raw zenoh-python ping-pong RTT between two OS processes on loopback.

No project code is involved: this is the floor that the transport adapter adds to.
The parent listens on a free TCP port on 127.0.0.1 (multicast scouting off, unique key prefix),
spawns this file again as an echo peer that connects to it, and measures the round trip
``put(ping)`` -> peer callback -> ``put(pong)`` -> parent receiver, back-to-back and paced at
1 kHz, for three ways of receiving a sample in Python:

- ``indirect``: a plain Python callable (zenoh-python runs it on its own Python thread),
- ``direct``: ``zenoh.handlers.Callback(fn, indirect=False)`` (run on the Zenoh network thread),
- ``channel``: a ``RingChannel`` handler drained by a blocking ``recv()`` in the caller
  (``recv`` has no timeout: if the echo peer died, this mode would hang).

For the paced series it also reports the pinging process's CPU per round trip
(``getrusage``: all its threads, Zenoh's included). ``--runtime single_worker`` runs both
processes with ``teleop_config.transport.SINGLE_WORKER_RUNTIME`` (``ZENOH_RUNTIME``),
``--runtime zenoh_default`` with Zenoh's own pools; without the flag the environment decides.

Usage: ``teleop bench --only zenoh``; to compare Zenoh's thread pools (the measurement behind
``transport.runtime``), ``python -m services.bench.zenoh_raw [--quick] [--json] [--runtime R]``,
which is also the echo peer (``--echo ...``): the runtime is chosen once per process.
``run(quick)`` returns a dict of figures (microseconds) for use by other tools.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import json
import os
import resource
import subprocess
import sys
import threading
import time
import uuid

import numpy as np
import zenoh
from zenoh.handlers import Callback, RingChannel

from services.bench.result import entry
from services.transport.ports import free_port

__all__ = ["RECEIVE_MODES", "bench", "main", "open_session", "run", "run_mode"]

RECEIVE_MODES = ("indirect", "direct", "channel")
_TIMEOUT_S = 5.0


def open_session(listen: list[str], connect: list[str]) -> zenoh.Session:
    """A peer session with explicit endpoints and multicast scouting off."""
    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps("peer"))
    conf.insert_json5("listen/endpoints", json.dumps(listen))
    conf.insert_json5("connect/endpoints", json.dumps(connect))
    conf.insert_json5("scouting/multicast/enabled", "false")
    return zenoh.open(conf)


def _declare_publisher(session: zenoh.Session, key: str) -> zenoh.Publisher:
    return session.declare_publisher(
        key,
        express=True,
        priority=zenoh.Priority.REAL_TIME,
        congestion_control=zenoh.CongestionControl.DROP,
    )


def _echo_main(prefix: str, connect: str, mode: str) -> None:
    """Echo peer: every ping payload is put back unchanged on the pong key."""
    session = open_session([], [connect])
    pong = _declare_publisher(session, f"{prefix}/pong")

    def on_ping(sample: zenoh.Sample) -> None:
        pong.put(sample.payload.to_bytes())

    handler = Callback(on_ping, indirect=False) if mode == "direct" else on_ping
    sub = session.declare_subscriber(f"{prefix}/ping", handler)
    print("READY", flush=True)
    sys.stdin.read()  # run until the parent closes our stdin
    sub.undeclare()
    session.close()


class _Receiver:
    """Wait for the pong carrying a given sequence number, in one of RECEIVE_MODES."""

    def __init__(self, session: zenoh.Session, key: str, mode: str) -> None:
        self._mode = mode
        self._last = -1
        self._cond = threading.Condition()
        if mode == "channel":
            self._sub = session.declare_subscriber(key, RingChannel(16))
        else:
            handler = Callback(self._on, indirect=False) if mode == "direct" else self._on
            self._sub = session.declare_subscriber(key, handler)

    def _on(self, sample: zenoh.Sample) -> None:
        seq = int.from_bytes(sample.payload.to_bytes()[:8], "little")
        with self._cond:
            self._last = seq
            self._cond.notify_all()

    def wait_seq(self, seq: int, timeout_s: float) -> bool:
        if self._mode == "channel":
            deadline = time.monotonic() + timeout_s
            while time.monotonic() < deadline:
                sample = self._sub.recv()
                if int.from_bytes(sample.payload.to_bytes()[:8], "little") >= seq:
                    return True
            return False
        with self._cond:
            return self._cond.wait_for(lambda: self._last >= seq, timeout_s)

    def close(self) -> None:
        self._sub.undeclare()


def _wait_matched(pub: zenoh.Publisher, timeout_s: float) -> bool:
    matched = threading.Event()
    listener = pub.declare_matching_listener(lambda st: st.matching and matched.set())
    if pub.matching_status.matching:
        matched.set()
    ok = matched.wait(timeout_s)
    listener.undeclare()
    return ok


def _ping_series(pub, receiver: _Receiver, n: int, start_seq: int, period_s: float) -> np.ndarray:
    """RTTs in microseconds of n pings; period_s = 0 sends back-to-back."""
    rtts = np.empty(n)
    payload = bytearray(64)
    t_next = time.perf_counter()
    for i in range(n):
        if period_s > 0.0:
            t_next += period_s
            delay = t_next - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
        seq = start_seq + i
        payload[:8] = seq.to_bytes(8, "little")
        t0 = time.perf_counter_ns()
        pub.put(bytes(payload))
        if not receiver.wait_seq(seq, _TIMEOUT_S):
            raise TimeoutError(f"pong {seq} not received within {_TIMEOUT_S} s")
        rtts[i] = (time.perf_counter_ns() - t0) / 1e3
    return rtts


def _stats(rtts_us: np.ndarray) -> dict[str, float]:
    return {
        "n": int(rtts_us.size),
        "p50_us": float(np.percentile(rtts_us, 50)),
        "p99_us": float(np.percentile(rtts_us, 99)),
        "max_us": float(rtts_us.max()),
    }


def _measure_put_cost_us(pub, n: int) -> float:
    payload = bytes(64)
    t0 = time.perf_counter_ns()
    for _ in range(n):
        pub.put(payload)
    return (time.perf_counter_ns() - t0) / 1e3 / n


def run_mode(mode: str, n: int) -> dict[str, object]:
    """Spawn an echo peer and measure RTT with the given receive mode."""
    prefix = f"bench-{uuid.uuid4().hex[:12]}"
    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    session = open_session([endpoint], [])
    peer = subprocess.Popen(
        [sys.executable, "-m", "services.bench.zenoh_raw", "--echo", prefix, endpoint, mode],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        if peer.stdout.readline().strip() != "READY":
            raise RuntimeError("echo peer did not start")
        pub = _declare_publisher(session, f"{prefix}/ping")
        receiver = _Receiver(session, f"{prefix}/pong", mode)
        if not _wait_matched(pub, _TIMEOUT_S):
            raise TimeoutError("echo peer's subscriber never matched")
        _ping_series(pub, receiver, 100, 0, 0.0)  # warm-up
        b2b = _ping_series(pub, receiver, n, 1_000, 0.0)
        cpu0 = _cpu_s()
        paced = _ping_series(pub, receiver, n, 1_000 + n, 1e-3)
        paced_cpu_us = (_cpu_s() - cpu0) / n * 1e6
        receiver.close()
        put_us = _measure_put_cost_us(session.declare_publisher(f"{prefix}/sink"), 10_000)
    finally:
        peer.stdin.close()
        peer.wait(timeout=10)
        session.close()
    return {"back_to_back": _stats(b2b), "paced_1khz": _stats(paced), "put_us": put_us,
            "paced_cpu_us_per_round_trip": paced_cpu_us}


def _cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def run(quick: bool = True, modes: tuple[str, ...] = RECEIVE_MODES) -> dict[str, object]:
    """Figures for every receive mode; quick uses 300 round trips per series, else 5000."""
    n = 300 if quick else 5_000
    out: dict[str, object] = {"zenoh": importlib.metadata.version("eclipse-zenoh"), "n": n}
    for mode in modes:
        out[mode] = run_mode(mode, n)
    return out


#: DESIGN.md: loopback RTT p50 "about 0.38 ms when pinged at 1 kHz" (a reference, not a
#: requirement of ours: this is Zenoh's floor, below the stack).
REFERENCE_PACED_P50_US = 380.0


def bench(quick: bool, context: dict) -> dict[str, dict]:
    """``{"zenoh_raw_rtt": entry}``; leaves the raw figures in ``context["zenoh_raw"]``."""
    res = run(quick)
    context["zenoh_raw"] = res
    figures: dict[str, float] = {"round_trips_per_series": res["n"]}
    for mode in RECEIVE_MODES:
        for series, short in (("back_to_back", "b2b"), ("paced_1khz", "paced")):
            s = res[mode][series]
            figures[f"{mode}_{short}_p50_us"] = s["p50_us"]
            figures[f"{mode}_{short}_p99_us"] = s["p99_us"]
        figures[f"{mode}_put_no_subscriber_us"] = res[mode]["put_us"]
        figures[f"{mode}_paced_cpu_us_per_rt"] = res[mode]["paced_cpu_us_per_round_trip"]
    return {"zenoh_raw_rtt": entry(
        figures, "indirect_paced_p50_us", REFERENCE_PACED_P50_US, "µs",
        "teleop bench --only zenoh",
        note="64 B ping-pong between two processes on loopback, no project code; target is "
             "DESIGN.md's earlier measurement (0.38 ms at 1 kHz), a reference, not a bound",
    )}


def _print(results: dict[str, object]) -> None:
    for mode in RECEIVE_MODES:
        r = results[mode]
        for series in ("back_to_back", "paced_1khz"):
            s = r[series]
            print(
                f"{mode:9s} {series:12s} n={s['n']:5d} p50={s['p50_us']:7.1f} us "
                f"p99={s['p99_us']:7.1f} us max={s['max_us']:8.1f} us"
            )
        print(f"{mode:9s} put (no subscriber) {r['put_us']:.2f} us; paced CPU "
              f"{r['paced_cpu_us_per_round_trip']:.0f} us per round trip")


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) == 4 and argv[0] == "--echo":
        _echo_main(argv[1], argv[2], argv[3])
        return
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="300 round trips per series")
    parser.add_argument("--json", action="store_true", help="print the result dict as JSON")
    parser.add_argument("--runtime", choices=("single_worker", "zenoh_default"),
                        help="Zenoh's thread pools for both processes (default: as the "
                             "environment's ZENOH_RUNTIME says)")
    args = parser.parse_args(argv)
    if args.runtime == "single_worker":
        from teleop_config.transport import SINGLE_WORKER_RUNTIME

        os.environ["ZENOH_RUNTIME"] = SINGLE_WORKER_RUNTIME  # the echo peer inherits it
    elif args.runtime == "zenoh_default":
        os.environ.pop("ZENOH_RUNTIME", None)
    res = run(quick=args.quick)
    if args.json:
        print(json.dumps(res, indent=2))
    else:
        _print(res)


if __name__ == "__main__":
    main()
