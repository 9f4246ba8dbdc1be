"""Per-tick quantities of a run that assertions bound, and the windows they look at.

Quantities (one value per tick, from the records):

* ``operator_force_n``: |F| of the simulated hand on the master handle (what the operator
  feels: the reflected force once the hand is in equilibrium);
* ``contact_force_n``: |F| measured by the slave's wrist F/T sensor;
* ``tracking_error_mm``: |x_s − x_m| in the common frame;
* ``coupling_error_mm``: |e_s| (position part of the slave's coupling error, eq. 36b);
* ``slave_speed_rad_s`` / ``master_speed_rad_s``: the largest |q̇| of the arm;
* ``slave_torque_nm`` / ``master_torque_nm``: the largest commanded |τ|;
* ``slave_drift_mm``: |x_s(k) − x_s(first tick of the window)|;
* ``engaged``: 1 on ticks where both sides are ENGAGED at full gain, else 0;
* ``age_s`` / ``age_m``: age in ticks of the peer pose each side used.
"""

from __future__ import annotations

import numpy as np

from teleop_core.metrics import engaged_mask

__all__ = ["QUANTITIES", "SOURCES", "STATISTICS", "quantity", "statistic"]


def _norm3(a: np.ndarray, scale: float = 1.0) -> np.ndarray:
    return np.linalg.norm(a[:, :3], axis=1) * scale


QUANTITIES = {
    "operator_force_n": lambda a: _norm3(a["hand_wrench_m"]),
    "contact_force_n": lambda a: _norm3(a["wrench_s"]),
    "tracking_error_mm": lambda a: np.linalg.norm(a["x_s"] - a["x_m"], axis=1) * 1000.0,
    "coupling_error_mm": lambda a: _norm3(a["e_s"], 1000.0),
    "slave_speed_rad_s": lambda a: np.abs(a["qd_s"]).max(axis=1),
    "master_speed_rad_s": lambda a: np.abs(a["qd_m"]).max(axis=1),
    "slave_torque_nm": lambda a: np.abs(a["tau_s"]).max(axis=1),
    "master_torque_nm": lambda a: np.abs(a["tau_m"]).max(axis=1),
    "slave_drift_mm": None,  # needs the window: see quantity()
    "engaged": lambda a: engaged_mask(a).astype(float),
    "age_s": lambda a: a["age_s"].astype(float),
    "age_m": lambda a: a["age_m"].astype(float),
}

#: The controllers whose rows a quantity reads (hardware rows are always complete). In
#: realtime a controller that misses a hardware tick leaves its row unfilled (zeros): those
#: ticks are left out of a window rather than read as zeros.
SOURCES: dict[str, tuple[str, ...]] = {
    "tracking_error_mm": ("master", "slave"),
    "coupling_error_mm": ("slave",),
    "slave_torque_nm": ("slave",),
    "master_torque_nm": ("master",),
    "slave_drift_mm": ("slave",),
    "engaged": ("master", "slave"),
    "age_s": ("slave",),
    "age_m": ("master",),
}

STATISTICS = {
    "max": np.max,
    "min": np.min,
    "mean": np.mean,
    "rms": lambda x: np.sqrt(np.mean(x * x)),
    "std": np.std,
    "p2p": np.ptp,
    "median": np.median,
    "p99": lambda x: np.percentile(x, 99),
}


def quantity(name: str, arrays, ticks: np.ndarray) -> np.ndarray:
    """The values of quantity ``name`` on ``ticks`` (an index array)."""
    if name == "slave_drift_mm":
        x = arrays["x_s"][ticks]
        return np.linalg.norm(x - x[:1], axis=1) * 1000.0
    return QUANTITIES[name](arrays)[ticks]


def statistic(name: str, values: np.ndarray) -> float | None:
    return None if values.size == 0 else float(STATISTICS[name](values))
