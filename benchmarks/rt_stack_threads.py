"""Where the CPU of the realtime stack goes: per process and per thread, in steady state.

Runs the four services with ``--clock realtime`` (``services.orchestrator.run_cell``, demo
scenario, ``--ticks`` ticks) and samples ``/proc/<pid>/task/*/stat`` of every service
between tick ``--from`` and tick ``--to`` of the slave-hw's telemetry, so start-up is
excluded. Prints CPU cores (CPU seconds per wall second) per process and per thread name
(Zenoh's ``rx-*``/``tx-*``/``net-*``/``app-*``, Python's main thread ``python``, ...),
and the loops' statistics. Optional ``--set key=value`` config overrides (e.g.
``run.realtime_priority=50``); nothing in the services is changed.

    /work/venv/bin/python benchmarks/rt_stack_threads.py [--ticks 6000] [--json]
"""

from __future__ import annotations

import argparse
import json
import time
import uuid

from services.bench.procstat import CpuSampler
from services.bench.realtime import loop_figures
from services.config import _parse_scalar, load_config
from services.orchestrator import run_cell


def measure(ticks: int, t_from: int, t_to: int, overrides: dict) -> dict:
    cfg = load_config(None, {"run.clock": "realtime", "run.max_ticks": ticks,
                             "transport.prefix": f"rt{uuid.uuid4().hex[:10]}", **overrides})
    sampled: dict = {}

    def control(procs, run) -> None:
        def wait_tick(t: int) -> bool:
            deadline = time.monotonic() + 120
            while run.progress.get("slave-hw", -1) < t:
                if time.monotonic() > deadline or any(p.poll() is not None
                                                      for p in procs.values()):
                    return False
                time.sleep(0.01)
            return True

        if not wait_tick(t_from):
            return
        sampler = CpuSampler({name: p.pid for name, p in procs.items()})
        sampler.start()
        if wait_tick(t_to):
            sampler.stop()
            sampled.update(sampler.cores())
            sampled["_wall_s"] = sampler.wall_s

    run = run_cell(cfg, control=control)
    return {"threads": sampled, "loops": loop_figures(run.finals), "ok": run.ok}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=6000)
    parser.add_argument("--from", dest="t_from", type=int, default=1500)
    parser.add_argument("--to", dest="t_to", type=int, default=5500)
    parser.add_argument("--set", action="append", default=[], help="config override k=v")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    overrides = {k: _parse_scalar(v) for k, v in (s.split("=", 1) for s in args.set)}
    res = measure(args.ticks, args.t_from, args.t_to, overrides)
    if args.json:
        print(json.dumps(res, indent=2))
        return
    wall = res["threads"].pop("_wall_s", float("nan"))
    print(f"steady state over {wall:.2f} s wall (ticks {args.t_from}-{args.t_to}); "
          "CPU cores per process and thread:")
    for name, threads in res["threads"].items():
        parts = ", ".join(f"{t} {c:.3f}" for t, c in threads.items() if t != "total")
        print(f"  {name:10s} total {threads['total']:.3f}: {parts}")
    print("loops:")
    for name, row in res["loops"].items():
        print(f"  {name:10s} period p50 {row['period_p50_us']:.0f} p99 {row['period_p99_us']:.0f}"
              f" µs, error p99 {row['period_error_p99_us']:.0f} µs, misses "
              f"{row['deadline_misses_pct']:.1f} %, compute p50 {row['compute_p50_us']:.0f} µs")


if __name__ == "__main__":
    main()
