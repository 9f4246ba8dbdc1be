"""``RerunSink``: the recorder's Rerun side. It is the only code that logs to Rerun.

One recording per run: every process of the run opens it with the same application id and
recording id, so the viewer merges their streams. Rows arrive in batches of ticks
(:meth:`RerunSink.log_rows`) and are sent with ``send_columns`` on three timelines (``tick``,
``sim_time``, ``wall_time``), one call per entity (paths in :mod:`dashboards.recorder.paths`).

Never blocks its caller: every call copies its inputs and hands the Rerun work to a worker
thread through a bounded queue; when the queue is full the item is dropped and counted
(``dropped``). Gaps are counted at once, in the caller's thread: a batch whose first tick is
past the tick after the last one logged (or a jump inside a batch) is a gap; ``gaps`` counts
them, ``missing_ticks`` the ticks lost, and each is logged (TextLog + scalar).
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from collections.abc import Callable, Mapping, Sequence

import numpy as np
import rerun as rr

from dashboards.recorder import columns as cols
from dashboards.recorder import paths
from dashboards.recorder.rows import RowBatch, validate_rows
from dashboards.recorder.scene import ArmScene, log_arm, log_environment, log_glyphs
from dashboards.recorder.series import SERIES, loop_series
from dashboards.recorder.sinks import open_sinks
from dashboards.recorder.zones_scene import log_zones
from teleop_records.sink_config import SinkConfig

__all__ = ["RerunSink"]

_log = logging.getLogger(__name__)
_STOP = object()


class RerunSink:
    """Logs one run into a Rerun recording (see the module docstring).

    ``period_s`` is the control period (``sim_time = tick × period_s``); ``force_scale`` is
    α·s, used only for the derived force plot; ``blueprint`` is sent with the recording.
    """

    def __init__(
        self, application_id: str, recording_id: str, config: SinkConfig | None = None, *,
        period_s: float = 1e-3, force_scale: float = 1.0, blueprint=None,
        queue_size: int = 256, threaded: bool = True,
    ) -> None:
        if not period_s > 0.0:
            raise ValueError(f"period_s: must be > 0, got {period_s}")
        self.config = config or SinkConfig()
        self.period_s = float(period_s)
        self.force_scale = float(force_scale)
        self.rec = rr.RecordingStream(application_id, recording_id=recording_id,
                                      default_enabled=self.config.any)
        self._procs = open_sinks(self.rec, self.config)
        self.gaps = 0
        self.missing_ticks = 0
        self.out_of_order = 0
        self.dropped = 0
        self.errors = 0
        self.rows_logged = 0
        self._next_tick: int | None = None
        self._arms: dict[str, ArmScene] = {}
        self._last_state: dict[str, object] = {}
        self._styled: set[str] = set()
        self._queue: queue.Queue = queue.Queue(maxsize=queue_size)
        self._worker = None
        if threaded:
            self._worker = threading.Thread(target=self._run, name="rerun-sink", daemon=True)
            self._worker.start()
        if blueprint is not None:
            self._submit(self.rec.send_blueprint, blueprint)
        self._submit(self._log_static_series)

    # ----------------------------------------------------------------- worker plumbing
    def _submit(self, fn: Callable, *args) -> bool:
        if self._worker is None:
            self._call(fn, args)
            return True
        try:
            self._queue.put_nowait((fn, args))
        except queue.Full:
            self.dropped += 1
            return False
        return True

    def _call(self, fn: Callable, args) -> None:
        try:
            fn(*args)
        except Exception:  # a logging failure must never reach the caller's loop
            self.errors += 1
            _log.exception("rerun sink: %s failed", getattr(fn, "__name__", fn))

    def _run(self) -> None:
        while True:
            item = self._queue.get()
            try:
                if item is _STOP:
                    return
                self._call(*item)
            finally:
                self._queue.task_done()

    def _send(self, path: str, indexes: list, columns) -> None:
        self.rec.send_columns(path, indexes=indexes, columns=columns)

    def _one(self, path: str, tick: int, columns) -> None:
        """One row at ``tick`` (single-row ``send_columns``: no stateful time)."""
        t = np.array([tick], dtype=np.int64)
        self._send(path, cols.time_columns(t, self.period_s, np.array([time.time_ns()])),
                   columns)

    # ----------------------------------------------------------------- static content
    def _log_static_series(self) -> None:
        for path, styled in SERIES.items():
            self._log_series_style(path, styled)

    def _style_once(self, path: str, *styled) -> None:
        """Name and colour the series of an entity created at run time (first use only)."""
        if path not in self._styled:
            self._styled.add(path)
            self._submit(self._log_series_style, path, styled)

    def _log_series_style(self, path: str, styled) -> None:
        names, colours = zip(*styled, strict=True)
        self.rec.log(path, rr.SeriesLines(names=list(names), colors=list(colours)),
                     static=True)

    def log_scene(
        self, master_urdf: str | None, slave_urdf: str | None, environment=None, *,
        master_joints: Sequence[str] | None = None, slave_joints: Sequence[str] | None = None,
        master_tool_link: str | None = "kraft_tool",
    ) -> None:
        """Both arms from their URDFs (synchronously: the joints must be known before the
        first rows), the environment boxes (``EnvironmentConfig``) and the pose glyphs."""
        self.flush()
        for side, urdf, names in (("master", master_urdf, master_joints),
                                  ("slave", slave_urdf, slave_joints)):
            if urdf is not None:
                self._arms[side] = log_arm(self.rec, side, urdf, names)
        if environment is not None:
            log_environment(self.rec, environment)
        tool = None
        if "master" in self._arms and master_tool_link is not None:
            tool = paths.MASTER_FRAME_PREFIX + master_tool_link
        log_glyphs(self.rec, tool)

    def log_zones(self, zones) -> int:
        """The virtual walls (a ``teleop_core.zones.ZoneSet``) in the 3D view, static."""
        self.flush()
        return log_zones(self.rec, zones)

    def log_config(self, config_json: str) -> None:
        """The run's effective configuration (JSON), static, for reports from the file."""
        self._submit(self._log_static, paths.CONFIG,
                     rr.TextDocument(config_json, media_type="text/plain"))

    def _log_static(self, path: str, *entities) -> None:
        self.rec.log(path, *entities, static=True)

    # ----------------------------------------------------------------- per-tick rows
    def log_rows(
        self, arrays: Mapping[str, np.ndarray], phase, start_tick: int,
        wall_time_ns: np.ndarray | None = None,
    ) -> bool:
        """Log rows ``start_tick …`` (all fields of ``arrays`` have the same row count).

        ``arrays["tick"]``, if given, must start at ``start_tick`` and increase. Returns
        False if the batch was dropped (queue full). Raises ``ValueError`` on bad shapes.
        """
        batch = validate_rows(arrays, phase, start_tick, wall_time_ns)
        if batch.n == 0:
            return True
        self._count_gaps(batch.ticks)
        return self._submit(self._log_batch, batch)

    def _count_gaps(self, ticks: np.ndarray) -> None:
        starts = [] if self._next_tick is None else [(self._next_tick, int(ticks[0]))]
        jumps = np.nonzero(np.diff(ticks) > 1)[0]
        starts += [(int(ticks[i]) + 1, int(ticks[i + 1])) for i in jumps]
        for expected, got in starts:
            if got > expected:
                self.gaps += 1
                self.missing_ticks += got - expected
                self._submit(self._log_gap, expected, got)
            elif got < expected:
                self.out_of_order += 1
                self._submit(self._log_recorder_event, got,
                             f"rows out of order: tick {got} after {expected - 1}", "WARN")
        self._next_tick = int(ticks[-1]) + 1

    def _log_gap(self, expected: int, got: int) -> None:
        n = got - expected
        self._log_recorder_event(got, f"gap: ticks {expected}..{got - 1} missing ({n})", "WARN")
        self._one(paths.GAP_TICKS, got, rr.Scalars.columns(scalars=[float(n)]))

    def _log_recorder_event(self, tick: int, text: str, level: str) -> None:
        self._one(paths.RECORDER_LOG, tick, rr.TextLog.columns(text=[text], level=[level]))

    def _log_batch(self, b: RowBatch) -> None:
        index = cols.time_columns(b.ticks, self.period_s, b.wall_ns)
        batch = [*cols.record_columns(b.arrays, b.phase), *cols.pose_columns(b.arrays)]
        for side, field in (("master", "q_m"), ("slave", "q_s")):
            if side in self._arms and field in b.arrays:
                batch += cols.joint_columns(side, self._arms[side].joints, b.arrays[field])
        for path, columns in batch:
            self._send(path, index, columns)
        for path, columns, rows in cols.derived_columns(b.arrays, self.force_scale):
            self._send(path, cols.time_columns(b.ticks[rows], self.period_s, b.wall_ns[rows]),
                       columns)
        self._log_states(b)
        self.rows_logged += b.n

    def _log_states(self, b: RowBatch) -> None:
        streams = [(paths.STATE_PHASE, b.phase, str)]
        for path, field in ((paths.STATE_MASTER, "state_m"), (paths.STATE_SLAVE, "state_s")):
            if field in b.arrays:
                streams.append((path, b.arrays[field], cols.state_label))
        for path, values, label in streams:
            for t, columns in cols.state_change_columns(
                    b.ticks, values, self._last_state.get(path), label):
                wall = np.full(t.size, b.wall_ns[0])
                self._send(path, cols.time_columns(t, self.period_s, wall), columns)
            self._last_state[path] = values[-1]

    # ----------------------------------------------------------------- events and stats
    def log_transition(self, tick: int, side: str, change: str) -> None:
        """A safety-state transition of one side (TextLog ``/events/transitions``)."""
        self._submit(self._one, paths.TRANSITIONS, int(tick), [
            *rr.TextLog.columns(text=[f"{side}: {change}"], level=["INFO"]),
            *rr.AnyValues.columns(side=[side], change=[change]),
        ])

    def log_rejection(self, tick: int, service: str, reason: str, count: int) -> None:
        """``count`` messages rejected by ``service`` for ``reason`` (cumulative count)."""
        tick = int(tick)
        self._submit(self._one, paths.REJECTIONS, tick, [
            *rr.TextLog.columns(text=[f"{service}: {reason} × {count}"], level=["WARN"]),
            *rr.AnyValues.columns(service=[service], reason=[reason], count=[int(count)]),
        ])
        path = paths.rejection_path(service, reason)
        self._style_once(path, (f"{service}: {reason} (messages)", (214, 39, 40)))
        self._submit(self._one, path, tick, rr.Scalars.columns(scalars=[float(count)]))

    def log_loop_stats(self, name: str, ticks, period_ns=None, compute_ns=None) -> None:
        """Per-tick loop timing of loop ``name``: period and compute time (ns in, µs stored)."""
        ticks = np.asarray(ticks, dtype=np.int64)
        for quantity, ns in (("period_us", period_ns), ("compute_us", compute_ns)):
            if ns is None:
                continue
            us = np.asarray(ns, dtype=np.float64) / 1e3
            if us.shape != ticks.shape:
                raise ValueError(f"{quantity[:-3]}_ns: shape {us.shape} != ticks {ticks.shape}")
            path = paths.loop_path(name, quantity)
            self._style_once(path, loop_series(name, quantity))
            self._submit(self._series, path, ticks, us)

    def log_lyapunov(self, ticks, values) -> None:
        """Values of L (eq. 46) at ``ticks`` (``/stats/lyapunov``)."""
        ticks = np.asarray(ticks, dtype=np.int64)
        values = np.asarray(values, dtype=np.float64)
        if values.shape != ticks.shape:
            raise ValueError(f"values: shape {values.shape} != ticks {ticks.shape}")
        self._submit(self._series, paths.LYAPUNOV, ticks, values)

    def _series(self, path: str, ticks: np.ndarray, values: np.ndarray) -> None:
        wall = np.full(ticks.size, time.time_ns())
        self._send(path, cols.time_columns(ticks, self.period_s, wall),
                   rr.Scalars.columns(scalars=values))

    # ----------------------------------------------------------------- lifecycle
    def flush(self, timeout_s: float = 30.0) -> None:
        """Wait until everything queued so far has been handed to Rerun and written."""
        if self._worker is not None:
            self._queue.join()
        self.rec.flush(timeout_sec=timeout_s)

    def close(self, timeout_s: float = 30.0) -> None:
        """Flush, stop the worker, disconnect the sinks (writes the .rrd footer), end the
        web server child."""
        if self._worker is not None:
            self.flush(timeout_s)
            self._queue.put(_STOP)
            self._worker.join(timeout_s)
            self._worker = None
        self.rec.flush(timeout_sec=timeout_s)
        self.rec.disconnect()
        self._procs.close()

    def __enter__(self) -> RerunSink:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
