"""Benchmark of the message codec (thin wrapper of :mod:`services.bench.codec`).

``python benchmarks/bench_codec.py [--quick]``; the same as ``teleop bench --only codec``.
"""

from __future__ import annotations

import argparse

from services.bench.codec import HOT_PAIR, TARGET_US, main, median_us, run, sample_messages

__all__ = ["HOT_PAIR", "TARGET_US", "median_us", "run", "sample_messages"]

if __name__ == "__main__":
    parser = argparse.ArgumentParser(description="Median µs of encode and decode per message.")
    parser.add_argument("--quick", action="store_true", help="fewer repetitions")
    main(parser.parse_args().quick)
