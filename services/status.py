"""``teleop status``: a live view of a running cell, from the telemetry it already publishes.

Attaches to the cell's Zenoh network (a peer or router endpoint, the config's prefix and
cell), subscribes to ``<prefix>/<cell>/*/telemetry/*`` and shows, for every service: the
newest tick, its loop rate, deadline misses and p99 period over the last seconds, the
safety state and the age of the peer pose it used (controllers), its rejections, resyncs
and lockstep timeouts, and its CPU — what ``ros2 topic hz`` and ``htop`` give a ROS user.

:class:`StatusBoard` is the logic (batches in, rows out; no I/O); :func:`watch` the session
and the display (a refreshed table, or one snapshot as a table or JSON).
"""

from __future__ import annotations

import json
import sys
import threading
import time
from collections import deque
from dataclasses import asdict, dataclass

import numpy as np
from rich.console import Console
from rich.live import Live
from rich.table import Table

from services.deployment.collect import telemetry_pattern
from services.telemetry import LOOP_FIELD, TelemetryBatch, decode_batch
from services.transport import Transport
from teleop_core.safety.states import SafetyState

__all__ = ["ServiceStatus", "StatusBoard", "watch"]

#: A period this much longer than the nominal one is a deadline miss (as LoopStats counts).
MISS_FACTOR = 1.5
_STATE_FIELD = {"master": ("state_m", "age_m"), "slave": ("state_s", "age_s")}


@dataclass(frozen=True)
class ServiceStatus:
    """One service's line of the view (``None``: not known yet)."""

    service: str
    tick: int
    rate_hz: float | None
    misses_pct: float | None
    period_p99_us: float | None
    state: str | None
    peer_age_ticks: int | None
    rejected: int | None
    resyncs: int | None
    lockstep_timeouts: int | None
    cpu_pct: float | None
    last_seen_s: float


class StatusBoard:
    """Telemetry batches in, one :class:`ServiceStatus` per service out.

    Rates, misses and CPU are over the last ``window_s`` seconds of arrivals;
    ``period_s`` is the nominal period (``None`` in lockstep: no deadlines there).
    """

    def __init__(self, period_s: float | None, window_s: float = 2.0) -> None:
        self.period_ns = None if period_s is None else period_s * 1e9
        self.window_s = window_s
        self._samples: dict[str, deque] = {}  # (t, newest tick, cpu_s | None)
        self._periods: dict[str, deque] = {}  # (t, period_ns array)
        self._last: dict[str, TelemetryBatch] = {}
        self._state: dict[str, tuple[int, int]] = {}
        self.rejected_batches = 0
        self._lock = threading.Lock()

    def add_payload(self, payload: bytes, now: float | None = None) -> None:
        try:
            batch = decode_batch(payload)
        except ValueError:
            self.rejected_batches += 1
            return
        self.add(batch, time.monotonic() if now is None else now)

    def add(self, batch: TelemetryBatch, now: float) -> None:
        if batch.n == 0:
            return
        name = batch.service
        live = batch.live or {}
        with self._lock:
            self._samples.setdefault(name, deque()).append(
                (now, batch.start_tick + batch.n - 1, live.get("cpu_s")))
            loop = batch.arrays.get(LOOP_FIELD)
            if loop is not None:
                self._periods.setdefault(name, deque()).append((now, loop[:, 0].copy()))
            if name in _STATE_FIELD:
                state, age = (batch.arrays[f][-1] for f in _STATE_FIELD[name])
                self._state[name] = (int(state), int(age))
            self._last[name] = batch
            self._trim(name, now)

    def _trim(self, name: str, now: float) -> None:
        for table in (self._samples, self._periods):
            rows = table.get(name)
            while rows and len(rows) > 2 and now - rows[0][0] > self.window_s:
                rows.popleft()

    def rows(self, now: float | None = None) -> list[ServiceStatus]:
        now = time.monotonic() if now is None else now
        with self._lock:
            return [self._row(name, now) for name in sorted(self._last)]

    def _row(self, name: str, now: float) -> ServiceStatus:
        samples = self._samples[name]
        (t0, tick0, cpu0), (t1, tick1, cpu1) = samples[0], samples[-1]
        dt = t1 - t0
        rate = (tick1 - tick0) / dt if dt > 0 else None
        cpu = 100.0 * (cpu1 - cpu0) / dt if dt > 0 and None not in (cpu0, cpu1) else None
        misses = p99 = None
        periods = [p for _, p in self._periods.get(name, ())]
        if periods:
            flat = np.concatenate(periods)
            flat = flat[flat > 0]
            if flat.size:
                p99 = float(np.percentile(flat, 99)) / 1e3
                if self.period_ns is not None:
                    misses = 100.0 * float(np.mean(flat > MISS_FACTOR * self.period_ns))
        state, age = self._state.get(name, (None, None))
        live = self._last[name].live or {}
        return ServiceStatus(
            service=name, tick=tick1, rate_hz=rate, misses_pct=misses, period_p99_us=p99,
            state=None if state is None else SafetyState(state).name,
            peer_age_ticks=None if age is None or age < 0 else age,
            rejected=live.get("rejected"), resyncs=live.get("resyncs"),
            lockstep_timeouts=live.get("lockstep_timeouts"), cpu_pct=cpu,
            last_seen_s=now - t1)


def _table(rows: list[ServiceStatus], title: str):
    def fmt(value, spec: str = "") -> str:
        return "—" if value is None else format(value, spec)

    table = Table(title=title, caption="Hz, misses, p99 period and CPU over the last 2 s; "
                                        "age: of the peer pose used, ticks; lk-to: lockstep "
                                        "timeouts")
    for column in ("service", "tick", "Hz", "miss %", "p99 µs", "state", "age",
                   "rejected", "resyncs", "lk-to", "CPU %", "seen s"):
        left = column in ("service", "state")
        table.add_column(column, justify="left" if left else "right", no_wrap=left)
    for r in rows:
        table.add_row(r.service, str(r.tick), fmt(r.rate_hz, ".0f"), fmt(r.misses_pct, ".2f"),
                      fmt(r.period_p99_us, ".0f"), fmt(r.state), fmt(r.peer_age_ticks),
                      fmt(r.rejected), fmt(r.resyncs), fmt(r.lockstep_timeouts),
                      fmt(r.cpu_pct, ".0f"), f"{r.last_seen_s:.1f}")
    return table


def watch(config, *, seconds: float | None, as_json: bool, echo=print) -> int:
    """Attach to ``config``'s cell and show its status: live until Ctrl-C
    (``seconds=None``), or once after ``seconds``. 1 when no telemetry arrived."""
    period = None if config.run.clock == "sim" else 1.0 / config.run.rate_hz
    board = StatusBoard(period)
    t = config.transport
    where = f"cell {config.cell!r} under prefix {t.prefix!r} via {t.connect or 'scouting'}"
    with Transport(t) as transport:
        transport.subscribe(telemetry_pattern(config), board.add_payload)
        if seconds is not None:
            time.sleep(seconds)
            rows = board.rows()
            if as_json:
                echo(json.dumps({"cell": config.cell, "services": [asdict(r) for r in rows],
                                 "rejected_batches": board.rejected_batches}))
            else:
                # piped: wide enough for every column (a terminal gives its own width)
                Console(width=None if sys.stdout.isatty() else 132).print(_table(rows, where))
        else:
            try:
                with Live(_table([], where), refresh_per_second=2) as live:
                    while True:
                        time.sleep(0.5)
                        live.update(_table(board.rows(), where))
            except KeyboardInterrupt:
                pass
            rows = board.rows()
    if not rows:
        echo(f"no telemetry from {where}")
        return 1
    return 0
