"""CPU of idle processes: is an idle Zenoh session (or our service runtime) expensive?

Starts child processes that set something up and then only sleep, waits ``--settle``
seconds, then samples their CPU (``/proc``, per thread) for ``--seconds`` seconds:

- ``python``: the interpreter with zenoh, numpy and pybullet imported, nothing open;
- ``session``: one Zenoh peer session listening on loopback, nobody connected;
- ``pair``: two sessions (two processes) connected to each other, no traffic;
- ``runtime``: a :class:`services.procs.runtime.ServiceRuntime` (session, liveliness token,
  presence watcher, telemetry publisher) plus the controller's two subscriptions, connected
  to a hub session in another process, no traffic.

    /work/venv/bin/python benchmarks/rt_idle_cpu.py [--seconds 5]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
import uuid

from services.bench.procstat import CpuSampler
from services.transport.ports import free_port


def _child(kind: str, endpoint: str, prefix: str) -> None:
    import numpy  # noqa: F401
    import pybullet  # noqa: F401
    import zenoh

    from services.bench.zenoh_raw import open_session

    keep = []
    if kind == "session":
        keep.append(open_session(["tcp/127.0.0.1:0"], []))
    elif kind == "hub":
        keep.append(open_session([endpoint], []))
    elif kind == "pair":
        keep.append(open_session([], [endpoint]))
    elif kind == "runtime":
        from services.config import load_config
        from services.procs.runtime import ServiceRuntime
        from teleop_core.messages import JointState, PeerPose

        cfg = load_config(None, {"transport.connect": [endpoint],
                                 "transport.prefix": prefix})
        rt = ServiceRuntime(cfg, "slave")
        rt.inbox("slave", "hw/joint_state", JointState, fifo=False, sender="slave-hw")
        rt.inbox("master", "pose", PeerPose, fifo=True, sender="master")
        rt.publisher("slave", "hw/torque_cmd")
        rt.publisher("slave", "pose")
        keep.append(rt)
    del zenoh
    print("READY", flush=True)
    sys.stdin.read()


def _spawn(kind: str, endpoint: str, prefix: str) -> subprocess.Popen:
    p = subprocess.Popen([sys.executable, __file__, "--child", kind, endpoint, prefix],
                         stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    for line in p.stdout:
        if line.strip() == "READY":
            return p
    raise RuntimeError(f"child {kind} did not start")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=5.0)
    parser.add_argument("--settle", type=float, default=2.0)
    parser.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    if args.child:
        _child(*args.child)
        return
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    prefix = f"idle{uuid.uuid4().hex[:8]}"
    procs = {"hub": _spawn("hub", endpoint, prefix)}
    for kind in ("python", "session", "pair", "runtime"):
        procs[kind] = _spawn(kind, endpoint, prefix)
    try:
        time.sleep(args.settle)
        sampler = CpuSampler({k: p.pid for k, p in procs.items()})
        sampler.start()
        time.sleep(args.seconds)
        sampler.stop()
        cores = sampler.cores()
    finally:
        for p in procs.values():
            p.stdin.close()
            p.wait(timeout=10)
    if args.json:
        print(json.dumps(cores, indent=2))
        return
    print(f"idle CPU over {sampler.wall_s:.1f} s (cores; 0.01 = 1 % of one core):")
    for name, threads in cores.items():
        parts = ", ".join(f"{t} {c:.3f}" for t, c in threads.items() if t != "total")
        print(f"  {name:8s} total {threads['total']:.3f}  {parts}")


if __name__ == "__main__":
    main()
