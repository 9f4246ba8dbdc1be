"""One benchmark's result entry, percentile helpers and a description of the machine.

Every entry has the same shape (the JSON layout of ``teleop bench --json``)::

    {"figures": {...}, "target": 50.0, "unit": "µs", "kind": "max",
     "figure": "median_us", "ratio": 0.8, "met": true, "command": "teleop bench --only tick"}

``kind`` is ``"max"`` for a target the figure must not exceed (ratio = figure / target) and
``"min"`` for one it must reach (ratio = target / figure), so that ``ratio <= 1`` always
means met.
"""

from __future__ import annotations

import importlib.metadata
import os
import platform
import sys

import numpy as np

__all__ = ["entry", "machine_info", "percentiles_us"]


def percentiles_us(values_ns, scale: float = 1e-3) -> dict[str, float]:
    """``{"median_us", "p99_us", "max_us", "n"}`` of a sequence of nanoseconds."""
    a = np.asarray(values_ns, dtype=float) * scale
    if a.size == 0:
        return {"median_us": float("nan"), "p99_us": float("nan"), "max_us": float("nan"),
                "n": 0}
    return {
        "median_us": float(np.median(a)),
        "p99_us": float(np.percentile(a, 99)),
        "max_us": float(a.max()),
        "n": int(a.size),
    }


def entry(figures: dict, figure: str, target: float, unit: str, command: str,
          kind: str = "max", note: str | None = None) -> dict:
    """A result entry; ``figure`` names the key of ``figures`` compared with ``target``."""
    if kind not in ("max", "min"):
        raise ValueError(f"kind: expected 'max' or 'min', got {kind!r}")
    value = float(figures[figure])
    if not np.isfinite(value) or value < 0:
        ratio = float("inf")
    elif kind == "max":
        ratio = value / target
    else:
        ratio = float("inf") if value == 0 else target / value
    out = {
        "figures": figures,
        "figure": figure,
        "target": float(target),
        "unit": unit,
        "kind": kind,
        "ratio": float(ratio),
        "met": bool(ratio <= 1.0),
        "command": command,
    }
    if note:
        out["note"] = note
    return out


def _version(name: str) -> str | None:
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return None


def _cpu_model() -> str | None:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or None


def machine_info() -> dict:
    """CPU count and model, load average, OS, Python and the versions that matter."""
    try:
        load = [round(x, 2) for x in os.getloadavg()]
    except OSError:
        load = None
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:
        usable = os.cpu_count()
    return {
        "cpu_count": os.cpu_count(),
        "cpus_usable": usable,
        "cpu_model": _cpu_model(),
        "load_average_1_5_15": load,
        "platform": platform.platform(),
        "python": platform.python_version(),
        "python_implementation": sys.implementation.name,
        "numpy": np.__version__,
        "eclipse-zenoh": _version("eclipse-zenoh"),
        "pybullet": _version("pybullet"),
        "pydantic": _version("pydantic"),
        "note": "shared machine: other jobs may run at the same time; figures vary run to run",
    }
