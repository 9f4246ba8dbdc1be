"""Cost of logging: ``python -m services.recorder.bench [--batches N] [--ticks T]``.

Records a reference run once, then feeds its rows to a ``RerunSink`` writing an .rrd in a
temporary directory, ``--ticks`` rows per ``log_rows`` call, and prints the median and p90
time per batch of (a) the whole Rerun work done synchronously (``threaded=False``: building
the columns and ``send_columns`` for ~75 entities, both URDF arms animated) and (b) what the
caller pays with the worker thread (copy + enqueue).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from services.recorder import RerunSink, SinkConfig

__all__ = ["main", "time_batches"]


def time_batches(rec, period_s: float, ticks: int, batches: int, threaded: bool,
                 rrd: Path, scene=None) -> np.ndarray:
    """Seconds per ``log_rows`` call over ``batches`` batches of ``ticks`` rows."""
    sink = RerunSink("teleop-bench", f"bench-{threaded}", SinkConfig(rrd_path=str(rrd)),
                     period_s=period_s, threaded=threaded)
    if scene is not None:
        sink.log_scene(*scene)
    out = []
    try:
        for b in range(batches):
            k = (b * ticks) % max(rec.n - ticks + 1, 1)
            rows = {name: arr[k:k + ticks] for name, arr in rec.arrays.items()}
            rows["tick"] = b * ticks + np.arange(ticks)
            t0 = time.perf_counter()
            sink.log_rows(rows, rec.phase[k:k + ticks], b * ticks)
            out.append(time.perf_counter() - t0)
            if threaded:
                sink.flush()  # one batch in flight at a time: time the caller's side only
    finally:
        sink.close()
    return np.array(out)


def main(argv: list[str] | None = None) -> None:
    from services.config import load_config
    from services.local import run_reference
    from sim_hw.kraft_urdf import kraft_urdf_path

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batches", type=int, default=20)
    parser.add_argument("--ticks", type=int, default=1000)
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


if __name__ == "__main__":  # pragma: no cover
    main()
