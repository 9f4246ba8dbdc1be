"""Telemetry collection for deployments: records of a cell from its services' batches.

:class:`Collector` assembles :class:`~teleop_records.records.Records` from telemetry payloads (any
thread may call :meth:`Collector.add`), keeps the newest tick of every service and the state
transitions as they arrive, and lets a test or a benchmark wait on them.

A collector can listen in this process (:meth:`Collector.attach` on an open ``Transport``) or
in another network namespace: ``python -m services.deployment.collect --config FILE`` subscribes
there and writes every batch to its stdout as one base64 line; :class:`CollectorProcess`
starts it (with a command prefix such as ``ip netns exec NS``) and feeds a local collector.
"""

from __future__ import annotations

import argparse
import base64
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Sequence

import numpy as np

from services.nodes import build
from services.telemetry import RecordAssembler, decode_batch
from services.transport import Transport
from teleop_config.cell import load_config
from teleop_records.records import Records

__all__ = ["Collector", "CollectorProcess", "run_ticks", "telemetry_pattern"]

SERVICES_OF_CELL = ("master-hw", "master", "slave", "slave-hw")


def run_ticks(config) -> int:
    """Ticks of the run of ``config`` (as the orchestrator counts them)."""
    return config.run.max_ticks or build.motion_of(config).ticks(1.0 / config.run.rate_hz)


def telemetry_pattern(config, side: str = "*") -> str:
    """``<prefix>/<cell>/<side>/telemetry/*``: the telemetry of one cell."""
    return f"{config.transport.prefix}/{config.transport.cell}/{side}/telemetry/*"


class Collector:
    """Records of one cell, assembled from telemetry batches as they arrive."""

    def __init__(self, config) -> None:
        self.n = run_ticks(config)
        self._assembler = RecordAssembler(self.n, 6, 7)
        self._cond = threading.Condition()
        self.progress: dict[str, int] = {}
        self.events: list[tuple[int, str, str]] = []  # (tick, side, change), arrival order
        self.rejected = 0
        self.batches = 0

    def add(self, payload: bytes) -> None:
        """One telemetry payload (bytes); undecodable ones are counted in ``rejected``."""
        try:
            batch = decode_batch(payload)
        except ValueError:
            with self._cond:
                self.rejected += 1
            return
        with self._cond:
            self._assembler.add(batch)
            self.batches += 1
            newest = batch.start_tick + batch.n - 1
            self.progress[batch.service] = max(self.progress.get(batch.service, -1), newest)
            self.events += [(int(e["tick"]), e["side"], e["change"]) for e in batch.events]
            self._cond.notify_all()

    def attach(self, transport, config) -> None:
        """Subscribe ``transport`` (open, same prefix) to the telemetry of ``config``'s cell."""
        transport.subscribe(telemetry_pattern(config), self.add)

    # -- waiting -----------------------------------------------------------------------------
    def wait(self, predicate: Callable[[Collector], bool], timeout: float) -> bool:
        """Block until ``predicate(self)`` holds (checked at every batch); False on timeout."""
        with self._cond:
            return self._cond.wait_for(lambda: predicate(self), timeout)

    def wait_progress(self, service: str, tick: int, timeout: float) -> bool:
        return self.wait(lambda c: c.progress.get(service, -1) >= tick, timeout)

    def has_event(self, side: str, change: str, after: int = -1) -> bool:
        return any(s == side and c == change and t > after for t, s, c in self.events)

    def wait_event(self, side: str, change: str, timeout: float, after: int = -1) -> bool:
        return self.wait(lambda c: c.has_event(side, change, after), timeout)

    def event_ticks(self, side: str, change: str) -> list[int]:
        with self._cond:
            return sorted(t for t, s, c in self.events if s == side and c == change)

    # -- results -----------------------------------------------------------------------------
    def complete(self) -> bool:
        with self._cond:
            return self._assembler.complete()

    def coverage(self) -> dict[str, float]:
        """Fraction of the run's ticks received from each service."""
        with self._cond:
            return {s: float(f.mean()) for s, f in self._assembler.filled.items()}

    def loop_ns(self) -> dict[str, np.ndarray]:
        """Each service's per-tick ``[period_ns, compute_ns]`` received so far (copies)."""
        with self._cond:
            return {s: ns.copy() for s, ns in self._assembler.loop_ns.items()}

    def filled(self, service: str, stop: int) -> bool:
        """Every tick below ``stop`` received from ``service``."""
        with self._cond:
            return bool(self._assembler.filled[service][:stop].all())

    @property
    def finals(self) -> dict[str, dict]:
        with self._cond:
            return dict(self._assembler.finals)

    def drain(self, services: Sequence[str] = SERVICES_OF_CELL, timeout: float = 2.0) -> bool:
        """The last batches travel after the processes exit: wait for every final block."""
        return self.wait(lambda c: c._assembler.complete()
                         and set(services) <= set(c._assembler.finals), timeout)

    def records(self) -> Records:
        with self._cond:
            return self._assembler.finish()


class CollectorProcess:
    """``python -m services.deployment.collect`` in a child process (another namespace)."""

    def __init__(self, collector: Collector, config_path: str, *,
                 prefix_cmd: Sequence[str] = (), patterns: Sequence[str] = ()) -> None:
        argv = [*prefix_cmd, sys.executable, "-m", "services.deployment.collect",
                "--config", str(config_path)]
        for pattern in patterns:
            argv += ["--pattern", pattern]
        self.collector = collector
        self.ready = threading.Event()
        self.errors: list[str] = []
        self.proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     text=True)
        threading.Thread(target=self._read, daemon=True).start()
        threading.Thread(target=self._err, daemon=True).start()

    def _read(self) -> None:
        for line in iter(self.proc.stdout.readline, ""):
            if line.startswith("READY"):
                self.ready.set()
            elif line.startswith("B "):
                self.collector.add(base64.b64decode(line[2:]))

    def _err(self) -> None:
        for line in iter(self.proc.stderr.readline, ""):
            self.errors.append(line.rstrip("\n"))

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
        try:
            self.proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()


def main(argv: list[str] | None = None) -> int:
    """Subscribe to telemetry and print ``B <base64>`` per batch until stdin-less death."""
    parser = argparse.ArgumentParser(prog="python -m services.deployment.collect")
    parser.add_argument("--config", required=True)
    parser.add_argument("--pattern", action="append", default=None,
                        help="key expressions (default: the cell's telemetry)")
    args = parser.parse_args(argv)
    config = load_config(args.config)
    lock = threading.Lock()

    def emit(payload: bytes) -> None:
        line = "B " + base64.b64encode(payload).decode() + "\n"
        with lock:
            sys.stdout.write(line)
            sys.stdout.flush()

    with Transport(config.transport) as transport:
        for pattern in args.pattern or [telemetry_pattern(config)]:
            transport.subscribe(pattern, emit)
        print("READY", transport.zid, flush=True)
        try:
            while True:
                time.sleep(3600)
        except KeyboardInterrupt:
            pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
