"""``teleop tune --config FILE``: print the gain-selection report, exit 1 if a check fails."""

from __future__ import annotations

import contextlib
import ctypes
import json
import os
import sys
from pathlib import Path

from rich.console import Console

from services.tune.report import DEFAULT_SAMPLES, build_report, render_report
from teleop_config.cell import ConfigError, load_config

__all__ = ["tune_command"]


@contextlib.contextmanager
def _c_stdout_silenced():
    """pybullet's C code prints ("argv[0]=") on file descriptor 1: send it to /dev/null while
    the models load, so that ``--json`` output stays parseable."""
    sys.stdout.flush()
    libc = ctypes.CDLL(None)
    saved, null = os.dup(1), os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, 1)
    try:
        yield
    finally:
        libc.fflush(None)
        os.dup2(saved, 1)
        os.close(saved)
        os.close(null)


def tune_command(config: Path | None, json_out: bool = False,
                 samples: int = DEFAULT_SAMPLES) -> int:
    """Load ``config`` (None: the defaults, plus ``TELEOP__*`` overrides as everywhere),
    print the report (``json_out``: as JSON on stdout) and return the exit code: 0 when
    every check passes, 1 when one fails, 2 when the configuration cannot be loaded."""
    try:
        cfg = load_config(config)
    except ConfigError as exc:
        print(f"config: {exc}", file=sys.stderr)
        return 2
    with _c_stdout_silenced():
        report = build_report(cfg, samples=samples,
                              config_path=None if config is None else str(config))
    if json_out:
        print(json.dumps(report, indent=2))
    else:
        render_report(report, Console())
    return report["summary"]["exit_code"]
