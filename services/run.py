"""``python -m services.run NAME --config FILE``: run one service process.

The same entry point is behind ``teleop run NAME``; ``teleop up`` and ``teleop demo`` start
four of these as separate OS processes.
"""

from __future__ import annotations

import argparse
import cProfile
import logging
import os
import sys
import traceback

from services.procs.runtime import LockstepStuck
from teleop_config.cell import ConfigError, load_config
from teleop_config.names import EXTRA_SERVICES, SERVICES

__all__ = ["main", "run_service"]


#: Exit code of a service whose lockstep run cannot go on (``LockstepStuck``).
EXIT_STUCK = 3


def run_service(name: str, config) -> int:
    """Dispatch to the service's typed ``main(config, name)``; a lockstep run that cannot go
    on (``services.procs.runtime.LockstepStuck``) is logged and exits :data:`EXIT_STUCK`."""
    try:
        return _dispatch(name, config)
    except LockstepStuck as exc:
        logging.getLogger("services.run").error("%s", exc)
        return EXIT_STUCK


def _dispatch(name: str, config) -> int:
    if name in ("master-hw", "slave-hw"):
        from services.procs.hw import main as hw_main

        return hw_main(config, name)
    if name in ("master", "slave"):
        from services.procs.control import main as control_main

        return control_main(config, name)
    if name == "recorder":
        from services.procs.recorder import main as recorder_main

        return recorder_main(config, name)
    raise ValueError(f"service: unknown {name!r}; known: {SERVICES + EXTRA_SERVICES}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m services.run")
    parser.add_argument("name", choices=SERVICES + EXTRA_SERVICES)
    parser.add_argument("--config", default=None)
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format=f"%(levelname)s {args.name}: %(message)s")
    try:
        config = load_config(args.config)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    profile = os.environ.get("TELEOP_PROFILE_DIR")
    if profile:  # developer aid: per-service cProfile dumps

        with cProfile.Profile() as prof:
            code = run_service(args.name, config)
        prof.dump_stats(os.path.join(profile, f"{args.name}.prof"))
        return code
    return run_service(args.name, config)


def _exit_now(code: int) -> None:
    """Leave without the interpreter's teardown: the service has flushed its telemetry and
    closed its session; collecting the whole heap (numba's and pybullet's with it) took
    ~0.5 s more, which a supervisor's stop bound pays."""
    logging.shutdown()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


def _main_then_exit() -> None:
    """``main()``, then :func:`_exit_now` whatever happened: a service that raised once
    its Zenoh session was open would otherwise never exit (zenoh-python's callback thread
    is not a daemon), and ``teleop demo`` would wait for it until its timeout."""
    try:
        code = main()
    except SystemExit as exc:  # argparse
        code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    except KeyboardInterrupt:
        code = 130
    except BaseException:
        traceback.print_exc()
        code = 1
    _exit_now(code)


if __name__ == "__main__":
    _main_then_exit()
