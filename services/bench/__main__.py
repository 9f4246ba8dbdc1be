"""``python -m services.bench [--quick] [--json PATH] [--only NAME ...] [--repeat N]``: the same as
``teleop bench`` without the typer CLI."""

from __future__ import annotations

import argparse
import sys

from services.bench.cli import bench_command


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m services.bench",
                                     description="Performance figures against their targets.")
    parser.add_argument("--quick", action="store_true", help="shorter runs (~4 min)")
    parser.add_argument("--json", dest="json_path", help="write the results here")
    parser.add_argument("--only", action="append", help="group or entry (repeatable, or a,b)")
    parser.add_argument("--repeat", type=int, default=1, help="runs; prints medians and ranges")
    args = parser.parse_args(argv)
    return bench_command(args.quick, args.json_path, args.only, args.repeat)


if __name__ == "__main__":
    sys.exit(main())
