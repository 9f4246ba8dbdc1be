"""The transport floor of a realtime cell: its messages alone, without any work.

Four OS processes stand for master-hw, master, slave and slave-hw, pinned by site and
SCHED_FIFO as the realtime cell is (hardware 50, controllers 49), and exchange what the
cell exchanges per 1 kHz tick, with payloads of the real sizes: each hardware wakes on its
deadline and sends a joint state (232 B); each controller waits for it and sends a torque
(100 B) to its hardware and a pose (252 B) to the other controller over zenoh-python (peer
mode, TCP loopback, one worker, express, DROP). The site-local pair goes one of two ways:

- ``zenoh``: as Zenoh samples (a RingChannel taken by the loop thread, as the services do);
- ``unix``: as Unix datagrams between the two loop threads (the cell's site link).

The figure is each variant's CPU (all threads of the four processes, ``process_time``) per
second of wall time over the measured ticks: what the cell pays before any physics or
control. ``teleop bench --only floor``; the worker is ``python -m services.bench.floor``.
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import tempfile
import time
import uuid

from services.bench.result import entry
from services.transport.ports import free_port

__all__ = ["bench", "run"]

ROLES = ("master-hw", "master", "slave", "slave-hw")
_SIZES = {"joint_state": 232, "torque": 100, "pose": 252}
_END = b"E"


class _Link:
    """The site-local stream a process receives (``recv``/``try_recv``) and the one it sends."""

    def __init__(self, session, variant: str, prefix: str, side: str, hw: bool, tmp: str):
        import zenoh

        mine, theirs = ("torque", "joint_state") if hw else ("joint_state", "torque")
        self.unix = variant == "unix"
        if self.unix:
            self._sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
            self._sock.bind(os.path.join(tmp, f"{side}-{mine}"))
            self._to = os.path.join(tmp, f"{side}-{theirs}")
            return
        self._sub = session.declare_subscriber(f"{prefix}/{side}/{mine}",
                                               zenoh.handlers.RingChannel(8))
        self._pub = session.declare_publisher(f"{prefix}/{side}/{theirs}", **_qos())

    def send(self, payload: bytes) -> None:
        if not self.unix:
            self._pub.put(payload)
            return
        try:
            self._sock.sendto(payload, self._to)
        except OSError:  # not bound yet, or its queue full: dropped, as the site link does
            pass

    def recv(self) -> bytes:
        return self._sock.recv(1024) if self.unix else self._sub.recv().payload.to_bytes()

    def drain(self) -> None:
        if self.unix:
            try:
                while True:
                    self._sock.recv(1024, socket.MSG_DONTWAIT)
            except BlockingIOError:
                return
        while self._sub.try_recv() is not None:
            pass


def _qos() -> dict:
    import zenoh

    return {"congestion_control": zenoh.CongestionControl.DROP,
            "priority": zenoh.Priority.REAL_TIME, "express": True}


def _worker(role: str, variant: str, prefix: str, ports: list[int], ticks: int,
            tmp: str) -> dict:
    import zenoh

    from teleop_config.transport import SINGLE_WORKER_RUNTIME

    os.environ["ZENOH_RUNTIME"] = SINGLE_WORKER_RUNTIME
    i, side = ROLES.index(role), ("master" if role.startswith("master") else "slave")
    hw = role.endswith("-hw")
    conf = zenoh.Config()
    conf.insert_json5("listen/endpoints", json.dumps([f"tcp/127.0.0.1:{ports[i]}"]))
    conf.insert_json5("connect/endpoints",
                      json.dumps([f"tcp/127.0.0.1:{ports[j]}" for j in range(i)]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("transport/shared_memory/enabled", "false")
    session = zenoh.open(conf)
    cpus = sorted(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {cpus[0] if side == "master" else cpus[-1]})
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(50 if hw else 49))
    except OSError:
        pass  # without the privilege: normal scheduling, as the services fall back to
    link = _Link(session, variant, prefix, side, hw, tmp)
    other = "slave" if side == "master" else "master"
    if not hw:
        pose_pub = session.declare_publisher(f"{prefix}/{side}/pose", **_qos())
        peer = session.declare_subscriber(f"{prefix}/{other}/pose",
                                          zenoh.handlers.RingChannel(8))
    time.sleep(2.0)  # every session connected, every socket bound
    js, tau, pose = (bytes(_SIZES[k]) for k in ("joint_state", "torque", "pose"))
    start, k, mark = time.monotonic_ns() + 50_000_000, 0, None
    while True:
        if k == ticks // 5:  # the first fifth warms up
            mark = (time.process_time(), time.monotonic())
        if hw:
            if k >= ticks:
                break
            delay = (start + k * 1_000_000 - time.monotonic_ns()) / 1e9
            if delay > 0:
                time.sleep(delay)
            link.drain()
            link.send(js)
        else:
            if link.recv()[:1] == _END:
                break
            while peer.try_recv() is not None:
                pass
            link.send(tau)
            pose_pub.put(pose)
        k += 1
    cpu, wall = time.process_time() - mark[0], time.monotonic() - mark[1]
    if hw:
        for _ in range(100):  # the controllers stop on this (some may be dropped)
            link.send(_END + js[1:])
            time.sleep(0.002)
    session.close()
    return {"role": role, "cores": cpu / wall}


def run(variant: str, ticks: int) -> dict[str, float]:
    """``{role: cores, "total": cores}`` of one run of ``variant`` (``zenoh`` or ``unix``)."""
    ports, prefix = [free_port() for _ in ROLES], f"floor{uuid.uuid4().hex[:10]}"
    with tempfile.TemporaryDirectory(prefix="teleop-floor-") as tmp:
        procs = [subprocess.Popen(
            [sys.executable, "-m", "services.bench.floor", role, variant, prefix,
             json.dumps(ports), str(ticks), tmp], stdout=subprocess.PIPE, text=True)
            for role in ROLES]
        try:
            rows = [json.loads(p.communicate(timeout=60 + ticks / 500)[0].splitlines()[-1])
                    for p in procs]
        finally:
            for p in procs:
                p.kill()
    out = {r["role"]: r["cores"] for r in rows}
    out["total"] = sum(out.values())
    return out


def bench(quick: bool, context: dict) -> dict[str, dict]:
    """``{"transport_floor_cores": entry}``: the two variants, one after the other, twice."""
    ticks = 3000 if quick else 8000
    figures: dict[str, float] = {"ticks": ticks}
    for variant in ("zenoh", "unix", "zenoh", "unix"):
        res = run(variant, ticks)
        for key, value in res.items():
            figures.setdefault(f"{variant}_{key}_cores", [])
            figures[f"{variant}_{key}_cores"].append(value)
    figures = {k: (min(v) if k.endswith("total_cores") else v[-1]) if isinstance(v, list)
               else v for k, v in figures.items()}
    return {"transport_floor_cores": entry(
        figures, "unix_total_cores", 0.7, "cores", "teleop bench --only floor",
        note="the cell's messages alone (no physics, no control); site-local pair as Unix "
             "datagrams (the site link) and, for comparison, as Zenoh samples; the lower of "
             "two runs each; target: the whole cell's budget (realtime_cell_cpu_cores)",
    )}


if __name__ == "__main__":
    r, v, p, ports_json, n, directory = sys.argv[1:7]
    print(json.dumps(_worker(r, v, p, json.loads(ports_json), int(n), directory)), flush=True)
