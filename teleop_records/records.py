"""Per-tick records of a run: preallocated arrays, one row per tick, the ground truth that
metrics, the summary, determinism checks and the recorder all read.

Both the one-process reference loop and the networked services fill the same fields from
the same node outputs, so records of the two can be compared array by array.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Records", "Transition", "passivity_row", "record_fields"]


def record_fields(dof_m: int, dof_s: int) -> dict[str, tuple[tuple[int, ...], type]]:
    """Field name → (shape of one row, dtype)."""
    f = np.float64
    return {
        "tick": ((), np.int64),
        "grip": ((), f),
        "state_m": ((), np.int8),
        "state_s": ((), np.int8),
        "gain_m": ((), f),
        "gain_s": ((), f),
        "q_m": ((dof_m,), f),
        "qd_m": ((dof_m,), f),
        "tau_m": ((dof_m,), f),
        "q_s": ((dof_s,), f),
        "qd_s": ((dof_s,), f),
        "tau_s": ((dof_s,), f),
        "x_m": ((3,), f),
        "eps_m": ((4,), f),
        "x_s": ((3,), f),
        "eps_s": ((4,), f),
        "e_s": ((6,), f),
        "wrench_s": ((6,), f),
        "hand_wrench_m": ((6,), f),
        "target_m": ((3,), f),
        "age_s": ((), np.int64),
        "age_m": ((), np.int64),
        "passivity_m": ((5,), f),
        "passivity_s": ((5,), f),
    }


def passivity_row(step) -> tuple[float, ...]:
    """``[E_in, E_out, margin (J), damping, dissipated (J)]`` of a passivity step, zeros
    when the layer is off (teleop_core.control.passivity)."""
    if step is None:
        return (0.0, 0.0, 0.0, 0.0, 0.0)
    return (step.energy_in_j, step.energy_out_j, step.margin_j, step.damping, step.dissipated_j)


@dataclass(frozen=True)
class Transition:
    tick: int
    side: str
    change: str


@dataclass
class Records:
    """Arrays of ``n`` rows; ``phase`` holds the operator script's label of every tick;
    ``present`` is False at the ticks whose row some service never produced (a realtime loop
    that skipped it: its fields are zeros there), True everywhere else."""

    n: int
    dof_m: int
    dof_s: int
    arrays: dict[str, np.ndarray] = field(init=False)
    phase: np.ndarray = field(init=False)
    present: np.ndarray = field(init=False)
    transitions: list[Transition] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.arrays = {
            name: np.zeros((self.n, *shape), dtype=dtype)
            for name, (shape, dtype) in record_fields(self.dof_m, self.dof_s).items()
        }
        self.phase = np.empty(self.n, dtype=object)
        self.present = np.ones(self.n, dtype=bool)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.arrays[name]

    def trimmed(self, n: int) -> Records:
        """The first ``n`` rows (a run that stopped early)."""
        out = Records(n, self.dof_m, self.dof_s, transitions=list(self.transitions))
        for name, arr in self.arrays.items():
            out.arrays[name] = arr[:n].copy()
        out.phase = self.phase[:n].copy()
        out.present = self.present[:n].copy()
        return out

    def equal(self, other: Records) -> list[str]:
        """Names of the fields that differ (bit for bit) from ``other``; empty if identical."""
        diff = [
            name for name, arr in self.arrays.items()
            if not np.array_equal(arr, other.arrays[name])
        ]
        if not np.array_equal(self.phase, other.phase):
            diff.append("phase")
        return diff
