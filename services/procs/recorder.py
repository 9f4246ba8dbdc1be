"""The ``recorder`` service: every telemetry stream of a cell, over Zenoh, into Rerun.

It is the only process that imports rerun. It subscribes to ``<side>/telemetry/*`` of the
cell, assembles the services' parts of each tick into full rows, and logs every tick that
all four services have reported, in order, in batches (``send_columns``); transitions,
rejection counters, loop statistics and L (after the run) follow. A control loop never waits
for it: telemetry is published with congestion control DROP; a batch that never arrives
shows up as a counted gap in the recording (``RerunSink.gaps``).
"""

from __future__ import annotations

import logging
import threading
import time

import numpy as np

from services.nodes import build
from services.procs import SERVICES
from services.procs.runtime import ServiceRuntime
from services.telemetry import RELAY_STREAM, SERVICE_FIELDS, RecordAssembler, decode_batch

__all__ = ["main"]

log = logging.getLogger(__name__)


class _Live:
    """Batches in; contiguous complete ticks out to the sink."""

    def __init__(self, config, sink) -> None:
        scenario = build.scenario_of(config)
        self.n = config.run.max_ticks or scenario.ticks(1.0 / config.run.rate_hz)
        self.asm = RecordAssembler(self.n, 6, 7)
        self.sink = sink
        self.lock = threading.Lock()
        self.logged = 0
        self.bad = 0
        self.batch_ticks = config.recorder.batch_ticks

    def __call__(self, payload: bytes) -> None:
        try:
            batch = decode_batch(payload)
        except ValueError:
            self.bad += 1
            return
        with self.lock:
            self.asm.add(batch)

    def flush(self, final: bool = False) -> None:
        with self.lock:
            done = np.logical_and.reduce([f for f in self.asm.filled.values()])
            stop = self.logged
            while stop < self.n and done[stop]:
                stop += 1
            if stop - self.logged < (1 if final else self.batch_ticks):
                if not final or stop == self.logged:
                    return
            rec = self.asm.records
            phases = self.asm.phase_labels(self.logged, stop)
            rows = {k: v[self.logged:stop].copy() for k, v in rec.arrays.items()}
            loops = {k: v[self.logged:stop].copy() for k, v in self.asm.loop_ns.items()}
        self.sink.log_rows(rows, phases, self.logged)
        ticks = rows["tick"]
        for service, ns in loops.items():
            self.sink.log_loop_stats(service, ticks, period_ns=ns[:, 0], compute_ns=ns[:, 1])
        self.logged = stop

    def finished(self) -> bool:
        with self.lock:
            return len(self.asm.finals) == len(SERVICE_FIELDS)


def main(config, name: str = "recorder") -> int:
    from dashboards.record import open_sink
    from services.procs.realtime import step_aside

    if config.run.clock == "realtime":
        step_aside(config.run)
    rt = ServiceRuntime(config, name)
    rt.install_signal_handlers()
    live = _Live(config, None)
    keys = rt.transport.keys
    if config.recorder.telemetry == "relay":  # the orchestrator's copy (services/config.py)
        rt.transport.subscribe(rt.transport.key("system", RELAY_STREAM), live)
    else:
        rt.transport.subscribe(f"{keys.prefix}/{config.cell}/*/telemetry/*", live)
    sink = live.sink = open_sink(config, config.recorder.sinks, config.recorder.recording_id)
    seen: set[str] = set()
    try:
        while not rt.stop.is_set() and not live.finished():
            live.flush()
            alive = {svc for svc in SERVICES if rt.alive(svc)}
            seen |= alive
            if seen == set(SERVICES) and not alive:
                log.warning("every service left without all final reports; closing")
                break
            time.sleep(0.05)
        time.sleep(0.2)  # the last batches of the other services
        live.flush(final=True)
        _finish(sink, live, config)
    finally:
        sink.close()
        rt.close({"recorded_ticks": live.logged, "gaps": sink.gaps, "bad_batches": live.bad})
    log.info("recorded %d of %d ticks (%d gaps)", live.logged, live.n, sink.gaps)
    return 0


def _finish(sink, live: _Live, config) -> None:
    rec = live.asm.finish()
    for t in rec.transitions:
        sink.log_transition(t.tick, t.side, t.change)
    for service, final in sorted(live.asm.finals.items()):
        for reason, count in (final.get("rejected") or {}).items():
            if count:
                sink.log_rejection(live.n - 1, service, reason, count)
    if live.logged:
        from dashboards.record import lyapunov_indices
        from services.summary import lyapunov_series

        idx = lyapunov_indices(rec, 10)
        if idx.size:
            sink.log_lyapunov(rec.arrays["tick"][idx], lyapunov_series(rec, config, idx))
