"""A checked, copied batch of per-tick rows, as handed from the caller to the sink's worker."""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

__all__ = ["RowBatch", "validate_rows"]


@dataclass(frozen=True)
class RowBatch:
    """``n`` rows: their ticks, wall stamps (ns since the epoch), fields and phase labels."""

    ticks: np.ndarray
    wall_ns: np.ndarray
    arrays: dict[str, np.ndarray]
    phase: np.ndarray

    @property
    def n(self) -> int:
        return int(self.ticks.size)


def validate_rows(
    arrays: Mapping[str, np.ndarray], phase, start_tick: int,
    wall_time_ns: np.ndarray | None = None,
) -> RowBatch:
    """Copy and check one batch; ``ValueError`` names the argument or field that is wrong.

    Rows without ``wall_time_ns`` are stamped with the time of this call.
    """
    copied = {name: np.array(value, copy=True) for name, value in arrays.items()}
    phase = np.asarray(phase, dtype=object).copy()
    if phase.ndim != 1:
        raise ValueError(f"phase: must be 1-D, got shape {phase.shape}")
    n = phase.size
    for name, arr in copied.items():
        if arr.ndim == 0 or arr.shape[0] != n:
            raise ValueError(f"arrays[{name!r}]: expected {n} rows (as phase), "
                             f"got shape {arr.shape}")
        if arr.ndim > 2:
            raise ValueError(f"arrays[{name!r}]: at most 2-D, got shape {arr.shape}")
    start_tick = int(start_tick)
    if "tick" in copied:
        ticks = copied["tick"].astype(np.int64)
        if n and ticks[0] != start_tick:
            raise ValueError(f"start_tick: {start_tick} != arrays['tick'][0] = {ticks[0]}")
        if n > 1 and not np.all(np.diff(ticks) > 0):
            raise ValueError("arrays['tick']: must be strictly increasing")
    else:
        ticks = start_tick + np.arange(n, dtype=np.int64)
    if wall_time_ns is None:
        wall = np.full(n, time.time_ns(), dtype=np.int64)
    else:
        wall = np.asarray(wall_time_ns, dtype=np.int64)
        if wall.shape != (n,):
            raise ValueError(f"wall_time_ns: expected shape ({n},), got {wall.shape}")
    return RowBatch(ticks, wall, copied, phase)
