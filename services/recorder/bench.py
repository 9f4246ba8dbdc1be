"""Cost and throughput of logging: ``python -m services.recorder.bench [--batches N]
[--ticks T]``.

Records a reference run once, then feeds its rows to a ``RerunSink`` writing an .rrd in a
temporary directory, ``--ticks`` rows per ``log_rows`` call, both URDF arms animated
(~80 entities per batch), and prints

* the time per batch of (a) the whole Rerun work done synchronously (``threaded=False``:
  building the columns and ``send_columns``) and (b) what the caller pays with the worker
  thread (copy + enqueue), median and p90;
* the throughput the sink sustains into the .rrd, rows per second from the first
  ``log_rows`` to the file closed (footer written): synchronous, and through the worker
  with every batch queued back to back (the figure counts only if nothing was dropped);
  and the CPU time per row of the whole process (all threads, Rerun's own included),
  which depends less than wall time on what else the machine runs.

The loop period with and without the recorder service is measured by
``python -m services.recorder.bench_loops``.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dashboards.recorder.sink import RerunSink
from teleop_records.sink_config import SinkConfig

__all__ = ["Throughput", "main", "throughput", "time_batches"]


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


def main(argv: list[str] | None = None) -> None:
    from services.config import load_config
    from services.local import run_reference
    from sim_hw.kraft_urdf import kraft_urdf_path

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batches", type=int, default=20)
    parser.add_argument("--ticks", type=int, default=1000)
    parser.add_argument("--throughput-batches", type=int, default=60)
    parser.add_argument("--repeats", type=int, default=3, help="throughput runs (median)")
    args = parser.parse_args(argv)
    config = load_config(overrides={"run.scenario": "demo", "run.max_ticks": 2000})
    rec = run_reference(config).records
    scene = (kraft_urdf_path(), config.slave_site.urdf_path(), config.slave_site.environment)
    period = 1.0 / config.run.rate_hz
    with tempfile.TemporaryDirectory() as tmp:
        for threaded in (False, True):
            s = time_batches(rec, period, args.ticks, args.batches, threaded,
                             Path(tmp) / f"b{threaded}.rrd", scene)
            what = "caller, worker thread" if threaded else "synchronous, all Rerun work"
            print(f"log_rows, {args.ticks} ticks/batch, {what}: median {np.median(s) * 1e3:.2f} "
                  f"ms, p90 {np.percentile(s, 90) * 1e3:.2f} ms "
                  f"({np.median(s) / args.ticks * 1e6:.1f} µs/tick), n={s.size}")
        for threaded in (False, True):
            ts = [throughput(rec, period, args.ticks, args.throughput_batches, threaded,
                             Path(tmp) / f"t{threaded}{i}.rrd", scene)
                  for i in range(args.repeats)]
            rates = sorted(t.rows_per_s for t in ts)
            cpu_us = np.median([t.cpu_s / t.rows * 1e6 for t in ts])
            what = "through the worker" if threaded else "synchronous"
            print(f"throughput into .rrd, {what}: median {np.median(rates):,.0f} rows/s "
                  f"(min {rates[0]:,.0f}, max {rates[-1]:,.0f}), CPU {cpu_us:.1f} µs/row; "
                  f"{ts[0].rows} rows per run, {len(ts)} runs, dropped "
                  f"{sum(t.dropped for t in ts)}, {ts[0].rrd_bytes / ts[0].rows:,.0f} B/row "
                  "incl. the scene")

if __name__ == "__main__":  # pragma: no cover
    main()
