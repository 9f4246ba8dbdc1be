"""What TLS, mTLS and access control cost: session open time and round trip through a router.

    /work/venv/bin/python -m services.security.bench [--opens 20] [--pings 1000] [--json]

For each of ``tcp`` (no security), ``tls`` (mTLS) and ``tls+acl`` (mTLS and the default cell
policy) a router and two clients run in this process on loopback: ``master`` puts on
``master/pose``, ``slave`` echoes it on ``slave/pose``, and the master times the echo
(back-to-back, one in flight). Figures vary by 2x with the load of this 2-core machine.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

from services.security.certs import init_certs
from services.security.defaults import default_policy
from services.security.tls import router_config, secure_client_config
from services.transport import Transport, ZenohConfig
from services.transport.config import validate_endpoint
from services.transport.ports import free_port

MODES = ("tcp", "tls", "tls+acl")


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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--opens", type=int, default=20)
    parser.add_argument("--pings", type=int, default=1000)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    results = run(args.opens, args.pings)
    if args.json:
        print(json.dumps(results, indent=2))
        return
    print(f"{'mode':<8} {'open p50':>9} {'open p99':>9} {'rtt p50':>9} {'rtt p99':>9}  (ms)")
    for mode, item in results.items():
        o, r = item["open"], item["rtt"]
        print(f"{mode:<8} {o['p50_ms']:>9} {o['p99_ms']:>9} {r['p50_ms']:>9} {r['p99_ms']:>9}")


if __name__ == "__main__":
    main()
