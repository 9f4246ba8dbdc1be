"""What TLS, mTLS and access control cost, ``teleop bench --only security``.

For each of ``tcp`` (no security), ``tls`` (mTLS) and ``tls+acl`` (mTLS and the default cell
policy) a router and two clients run in this process on loopback: ``master`` puts on
``master/pose``, ``slave`` echoes it on ``slave/pose``, and the master times the echo
(back-to-back, one in flight), after timing ``opens`` session opens (20; quick: 5) and
``pings`` round trips of 64 B (1000; quick: 200).

- ``security_session_open``: session open p50 with mTLS and the ACL; target ≤ 10 ms (a
  session opens once per process start);
- ``security_rtt_overhead``: RTT p50 with mTLS and the ACL over RTT p50 on plain TCP;
  target ≤ 1.25 (per message, security adds next to nothing).

Figures vary by 2x with the load of the 2-core machine.
"""

from __future__ import annotations

import statistics
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

from services.bench.result import entry
from services.security.certs import init_certs
from services.security.defaults import default_policy
from services.security.tls import router_config, secure_client_config
from services.transport import Transport, ZenohConfig
from services.transport.ports import free_port
from teleop_config.transport import validate_endpoint

__all__ = ["MODES", "OPEN_TARGET_MS", "RTT_RATIO_TARGET", "bench", "run"]

MODES = ("tcp", "tls", "tls+acl")
OPEN_TARGET_MS = 10.0
RTT_RATIO_TARGET = 1.25


def _configs(mode: str, certs: Path, prefix: str) -> tuple[ZenohConfig, Any]:
    port = free_port()
    if mode == "tcp":
        endpoint = validate_endpoint(f"tcp/127.0.0.1:{port}")
        router = ZenohConfig(mode="router", listen=[endpoint], prefix=prefix)

        def client(_identity: str) -> ZenohConfig:
            return ZenohConfig(mode="client", connect=[endpoint], prefix=prefix)

        return router, client
    endpoint = f"tls/127.0.0.1:{port}"
    policy = default_policy() if mode == "tls+acl" else None
    router = router_config(certs, [endpoint], policy=policy, prefix=prefix)
    return router, lambda identity: secure_client_config(certs, identity, [endpoint], prefix=prefix)


def _percentiles(values: list[float]) -> dict[str, float]:
    ordered = sorted(values)
    return {
        "p50_ms": round(statistics.median(ordered) * 1e3, 3),
        "p99_ms": round(ordered[min(len(ordered) - 1, int(0.99 * len(ordered)))] * 1e3, 3),
    }


def _rtt(master: Transport, slave: Transport, pings: int) -> list[float]:
    echo = slave.publisher(slave.key("slave", "pose"))
    slave.subscribe(slave.key("master", "pose"), echo.put)
    got = threading.Event()
    master.subscribe(master.key("slave", "pose"), lambda _payload: got.set())
    ping = master.publisher(master.key("master", "pose"))
    if not ping.wait_matched(10.0):
        raise RuntimeError("master/pose never matched")
    samples = []
    for _ in range(pings):
        got.clear()
        start = time.perf_counter()
        ping.put(b"x" * 64)
        if not got.wait(2.0):
            raise RuntimeError("echo lost")
        samples.append(time.perf_counter() - start)
    return samples[10:]  # first few include route set-up


def run(opens: int = 20, pings: int = 1000) -> dict[str, Any]:
    """Measure every mode; returns ``{mode: {"open": {...}, "rtt": {...}}}``."""
    results: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as tmp:
        certs = Path(tmp)
        init_certs(certs, ["master", "slave", "router"])
        for mode in MODES:
            router_cfg, client = _configs(mode, certs, f"bench-{int(time.time() * 1e6)}")
            with Transport(router_cfg):
                open_times = []
                for _ in range(opens):
                    start = time.perf_counter()
                    Transport(client("master")).open().close()
                    open_times.append(time.perf_counter() - start)
                with Transport(client("master")) as master, Transport(client("slave")) as slave:
                    rtt = _rtt(master, slave, pings)
            results[mode] = {"open": _percentiles(open_times), "rtt": _percentiles(rtt)}
    return results


def bench(quick: bool, context: dict) -> dict[str, dict]:
    """``{"security_session_open", "security_rtt_overhead"}`` for :func:`services.bench.run_all`."""
    opens, pings = (5, 200) if quick else (20, 1000)
    res = run(opens, pings)
    figures: dict[str, float | int] = {"opens": opens, "pings": pings}
    for mode, item in res.items():
        for what in ("open", "rtt"):
            for key, value in item[what].items():
                figures[f"{mode}_{what}_{key}"] = float(value)
    figures["tls+acl_over_tcp_rtt_p50"] = (figures["tls+acl_rtt_p50_ms"]
                                           / figures["tcp_rtt_p50_ms"])
    command = "teleop bench --only security"
    note = "router and two clients in this process on loopback; 64 B echo, one in flight"
    return {
        "security_session_open": entry(figures, "tls+acl_open_p50_ms", OPEN_TARGET_MS, "ms",
                                       command, note=note),
        "security_rtt_overhead": entry(dict(figures), "tls+acl_over_tcp_rtt_p50",
                                       RTT_RATIO_TARGET, "×", command, note=note),
    }
