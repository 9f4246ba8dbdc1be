"""Raw zenoh-python ping-pong RTT between two OS processes on loopback.

A thin wrapper of :mod:`services.bench.zenoh_raw` (the same as ``teleop bench --only zenoh``)::

    /work/venv/bin/python benchmarks/bench_zenoh_raw.py [--quick] [--json]
"""

from __future__ import annotations

from services.bench.zenoh_raw import RECEIVE_MODES, main, run, run_mode

__all__ = ["RECEIVE_MODES", "run", "run_mode"]

if __name__ == "__main__":
    main()
