"""One cell inside the recorder service: its telemetry in, its own Rerun recording out.

A :class:`CellRecorder` subscribes to the cell's telemetry (its services' own
``<prefix>/<cell>/<side>/telemetry/<service>`` keys, or the orchestrator's relay
``<prefix>/<cell>/system/telemetry/relay/all``), watches the cell's presence tokens, holds
the recorder's presence token in that cell (the loops wait for ``system/recorder`` before
tick 0 when their config records), and logs into the cell's own
:class:`~dashboards.recorder.sink.RerunSink` (recording id and file from
:mod:`services.procs.recorder_cells`). :class:`LiveRows` assembles the batches into full rows and
hands every tick that all four services have reported to the sink, in order, in batches.

A batch whose sender id is not ``<cell>/<service>`` is another cell's (or forged): it is
dropped and counted in ``LiveRows.foreign``, never logged, so nothing of one cell reaches
another cell's recording.
"""

from __future__ import annotations

import logging
import threading

import numpy as np

from dashboards.record import lyapunov_indices, open_sink
from services.nodes import build
from services.procs.recorder_cells import CellRecording
from services.telemetry import RELAY_STREAM, SERVICE_FIELDS, RecordAssembler, decode_batch
from services.transport import KeySpace
from services.transport.presence import PresenceWatcher
from teleop_config.names import SERVICES, SIDE_OF
from teleop_records.summary import lyapunov_series

__all__ = ["FINAL_WAIT_S", "CellRecorder", "LiveRows"]

log = logging.getLogger(__name__)

#: After the last final report (or the last service left), how long the other services'
#: last batches are waited for before the recording is closed.
FINAL_WAIT_S = 0.2


class LiveRows:
    """Batches of one cell in; contiguous complete ticks out to the sink."""

    def __init__(self, config, sink) -> None:
        motion = build.motion_of(config)
        self.n = config.run.max_ticks or motion.ticks(1.0 / config.run.rate_hz)
        self.asm = RecordAssembler(self.n, 6, 7)
        self.sink = sink
        self.cell = config.cell
        self.lock = threading.Lock()
        self.logged = 0
        self.bad = 0
        self.foreign = 0
        self.batch_ticks = config.recorder.batch_ticks

    def __call__(self, payload: bytes) -> None:
        try:
            batch = decode_batch(payload)
        except ValueError:
            self.bad += 1
            return
        if batch.sender_id != f"{self.cell}/{batch.service}":
            self.foreign += 1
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


class CellRecorder:
    """The recording of one cell (see the module docstring). Made, it is subscribed and
    present in its cell; :meth:`open` its recording, :meth:`poll` it, then :meth:`close`
    it (also when it closed itself: closing twice does nothing)."""

    def __init__(self, rt, plan: CellRecording) -> None:
        self.plan = plan
        self.cell = plan.cell
        config = plan.config
        transport = rt.transport
        keys = KeySpace(transport.keys.prefix, plan.cell)
        self.live = LiveRows(config, None)
        if config.recorder.telemetry == "relay":  # the orchestrator's copy (teleop_config/cell.py)
            transport.subscribe(keys.key("system", RELAY_STREAM), self.live)
        else:
            transport.subscribe(f"{keys.prefix}/{keys.cell}/*/telemetry/*", self.live)
        self._token = None
        if keys.cell == rt.transport.keys.cell:  # the runtime's own token and watcher
            self.presence, self._own_presence = rt.presence, True
        else:
            self._token = transport.session.liveliness().declare_token(
                keys.presence_key(SIDE_OF[rt.name], rt.name).expr)
            self.presence, self._own_presence = PresenceWatcher(transport.session, keys), False
        self.sink = None
        self._seen: set[str] = set()
        self._close_at: float | None = None
        self.closed = False

    def open(self) -> None:
        """The cell's Rerun recording, with the blueprint, scene and configuration (batches
        that arrive meanwhile wait in :class:`LiveRows`)."""
        self.sink = self.live.sink = open_sink(self.plan.config, self.plan.sinks,
                                               self.plan.recording_id)

    def poll(self, now: float) -> None:
        """Log what is complete; close the recording :data:`FINAL_WAIT_S` after every
        service sent its final report, or after all four were seen and are gone."""
        if self.closed:
            return
        self.live.flush()
        if self._close_at is None:
            alive = {s for s in SERVICES if self.presence.is_alive(f"{SIDE_OF[s]}/{s}")}
            self._seen |= alive
            if self.live.finished():
                self._close_at = now + FINAL_WAIT_S
            elif self._seen == set(SERVICES) and not alive:
                log.warning("%s: every service left without all final reports; closing",
                            self.cell)
                self._close_at = now + FINAL_WAIT_S
        elif now >= self._close_at:
            self.close()

    def close(self) -> None:
        """The last complete ticks, transitions, rejections and L; the file's footer; the
        presence token and watcher of another cell."""
        if self.closed:
            return
        self.closed = True
        try:
            if self.sink is not None:
                self.live.flush(final=True)
                _finish(self.sink, self.live, self.plan.config)
        finally:
            if self.sink is not None:
                self.sink.close()
            if self._token is not None:
                self._token.undeclare()
            if not self._own_presence:
                self.presence.close()
        if self.sink is None:
            return
        live = self.live
        log.info("%s: recorded %d of %d ticks (%d gaps, %d foreign batches) as recording %s%s",
                 self.cell, live.logged, live.n, self.sink.gaps, live.foreign,
                 self.plan.recording_id,
                 f" into {self.plan.sinks.rrd_path}" if self.plan.sinks.rrd_path else "")

    def stats(self) -> dict:
        return {"recorded_ticks": self.live.logged, "gaps": getattr(self.sink, "gaps", 0),
                "bad_batches": self.live.bad, "foreign_batches": self.live.foreign}


def _finish(sink, live: LiveRows, config) -> None:
    rec = live.asm.finish()
    for t in rec.transitions:
        sink.log_transition(t.tick, t.side, t.change)
    for service, final in sorted(live.asm.finals.items()):
        for reason, count in (final.get("rejected") or {}).items():
            if count:
                sink.log_rejection(live.n - 1, service, reason, count)
    if live.logged:
        idx = lyapunov_indices(rec, 10)
        if idx.size:
            sink.log_lyapunov(rec.arrays["tick"][idx], lyapunov_series(rec, config, idx))
