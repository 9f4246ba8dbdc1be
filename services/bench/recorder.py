"""Cost and throughput of logging into an .rrd, ``teleop bench --only recorder``.

Records a reference run once (2000 ticks of the demo), then feeds its rows to a
``RerunSink`` writing an .rrd in a temporary directory, 1000 rows per ``log_rows`` call,
both URDF arms animated (~80 entities per batch):

- ``recorder_log_rows``: the time per batch of (a) the whole Rerun work done synchronously
  (``threaded=False``: building the columns and ``send_columns``) and (b) what the caller
  pays with the worker thread (copy + enqueue), median and p90. The figure is (b) per tick:
  what a service's loop pays for its recorder; target ≤ 10 µs per tick (1 % of a 1 kHz
  period).
- ``recorder_throughput``: rows per second the sink sustains into the .rrd, from the first
  ``log_rows`` to the file closed (footer written), synchronous and through the worker with
  every batch queued back to back (the figure counts only if nothing was dropped: NaN
  otherwise), median of the runs; and the CPU time per row of the whole process (all
  threads, Rerun's own included). Target ≥ 10 000 rows/s, 10 × the 1 kHz control rate.

Quick: 5 timed batches, 1 throughput run of 20 batches; full: 20 batches, 3 runs of 60.
"""

from __future__ import annotations

import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dashboards.recorder.sink import RerunSink
from services.bench.result import entry
from teleop_records.sink_config import SinkConfig

__all__ = ["CALLER_TARGET_US_PER_TICK", "THROUGHPUT_TARGET_ROWS_S", "Throughput", "bench",
           "throughput", "time_batches"]

CALLER_TARGET_US_PER_TICK = 10.0
THROUGHPUT_TARGET_ROWS_S = 10_000.0
TICKS_PER_BATCH = 1000


def _batch(rec, b: int, ticks: int) -> tuple[dict, np.ndarray]:
    """Rows of batch ``b``: a window of the reference run, renumbered to ticks ``b·ticks…``."""
    k = (b * ticks) % max(rec.n - ticks + 1, 1)
    rows = {name: arr[k:k + ticks] for name, arr in rec.arrays.items()}
    rows["tick"] = b * ticks + np.arange(ticks)
    return rows, rec.phase[k:k + ticks]


def _sink(rrd: Path, period_s: float, threaded: bool, scene, queue_size: int = 256):
    sink = RerunSink("teleop-bench", f"bench-{threaded}", SinkConfig(rrd_path=str(rrd)),
                     period_s=period_s, threaded=threaded, queue_size=queue_size)
    if scene is not None:
        sink.log_scene(*scene)
    sink.flush()
    return sink


def time_batches(rec, period_s: float, ticks: int, batches: int, threaded: bool,
                 rrd: Path, scene=None) -> np.ndarray:
    """Seconds per ``log_rows`` call over ``batches`` batches of ``ticks`` rows."""
    sink = _sink(rrd, period_s, threaded, scene)
    out = []
    try:
        for b in range(batches):
            rows, phase = _batch(rec, b, ticks)
            t0 = time.perf_counter()
            sink.log_rows(rows, phase, b * ticks)
            out.append(time.perf_counter() - t0)
            if threaded:
                sink.flush()  # one batch in flight at a time: time the caller's side only
    finally:
        sink.close()
    return np.array(out)


@dataclass(frozen=True)
class Throughput:
    rows: int
    seconds: float
    cpu_s: float
    dropped: int
    rrd_bytes: int

    @property
    def rows_per_s(self) -> float:
        return self.rows / self.seconds


def throughput(rec, period_s: float, ticks: int, batches: int, threaded: bool, rrd: Path,
               scene=None) -> Throughput:
    """Rows per second from the first ``log_rows`` until the .rrd is closed, every batch
    handed over back to back (through the worker: as fast as the caller can queue them)."""
    sink = _sink(rrd, period_s, threaded, scene, queue_size=max(256, batches + 8))
    prepared = [_batch(rec, b, ticks) for b in range(batches)]
    t0, c0 = time.perf_counter(), time.process_time()
    for b, (rows, phase) in enumerate(prepared):
        sink.log_rows(rows, phase, b * ticks)
    sink.close()
    seconds, cpu_s = time.perf_counter() - t0, time.process_time() - c0
    return Throughput(sink.rows_logged, seconds, cpu_s, sink.dropped, rrd.stat().st_size)


def bench(quick: bool, context: dict) -> dict[str, dict]:
    """``{"recorder_log_rows", "recorder_throughput"}`` for :func:`services.bench.run_all`."""
    from services.local import run_reference
    from sim_hw.kraft_urdf import kraft_urdf_path
    from teleop_config.cell import load_config

    batches, tp_batches, repeats = (5, 20, 1) if quick else (20, 60, 3)
    ticks = TICKS_PER_BATCH
    config = load_config(overrides={"run.motion": "demo", "run.max_ticks": 2000})
    rec = run_reference(config).records
    scene = (kraft_urdf_path(), config.slave_site.urdf_path(), config.slave_site.environment)
    period = 1.0 / config.run.rate_hz
    cost: dict[str, float | int] = {"ticks_per_batch": ticks, "batches": batches}
    rate: dict[str, float | int] = {"rows_per_run": ticks * tp_batches, "runs": repeats}
    with tempfile.TemporaryDirectory() as tmp:
        for threaded, name in ((False, "sync"), (True, "worker_caller")):
            s = time_batches(rec, period, ticks, batches, threaded,
                             Path(tmp) / f"b{threaded}.rrd", scene)
            cost[f"{name}_median_ms"] = float(np.median(s) * 1e3)
            cost[f"{name}_p90_ms"] = float(np.percentile(s, 90) * 1e3)
            cost[f"{name}_us_per_tick"] = float(np.median(s) / ticks * 1e6)
        for threaded, name in ((False, "sync"), (True, "worker")):
            ts = [throughput(rec, period, ticks, tp_batches, threaded,
                             Path(tmp) / f"t{threaded}{i}.rrd", scene) for i in range(repeats)]
            dropped = sum(t.dropped for t in ts)
            rows_s = float(np.median([t.rows_per_s for t in ts]))
            rate[f"{name}_rows_per_s"] = rows_s if dropped == 0 else float("nan")
            rate[f"{name}_min_rows_per_s"] = float(min(t.rows_per_s for t in ts))
            rate[f"{name}_cpu_us_per_row"] = float(np.median([t.cpu_s / t.rows * 1e6
                                                              for t in ts]))
            rate[f"{name}_dropped"] = dropped
            rate[f"{name}_bytes_per_row"] = ts[0].rrd_bytes / ts[0].rows
    return {
        "recorder_log_rows": entry(
            cost, "worker_caller_us_per_tick", CALLER_TARGET_US_PER_TICK, "µs",
            "teleop bench --only recorder",
            note="RerunSink.log_rows of 1000-tick batches of the demo; worker_caller: what the "
                 "caller pays with the worker thread (copy + enqueue); sync: all Rerun work"),
        "recorder_throughput": entry(
            rate, "worker_rows_per_s", THROUGHPUT_TARGET_ROWS_S, "rows/s",
            "teleop bench --only recorder", kind="min",
            note="rows into the .rrd from the first log_rows to the file closed, batches "
                 "queued back to back; NaN if any was dropped; bytes per row incl. the scene"),
    }
