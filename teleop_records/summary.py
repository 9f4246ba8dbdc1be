"""The run summary shared by ``teleop sim``, ``teleop demo`` and the report.

JSON layout (stable; tests and the report read it)::

    {"motion", "clock", "ticks", "missing_ticks",
     "metrics": {position_rms_mm, orientation_rms, force_reflection_error_pct,
                 max_abs_torque_master, max_abs_torque_slave, elbow_rms_mm,
                 lyapunov_max_increase},
     "loops": {name: {ticks, period_p50_us, period_p99_us, compute_p50_us, deadline_misses}},
     "rejected": {service: {reason: count}},
     "states": [{"tick", "side", "change"}]}

``THRESHOLDS`` are the acceptance bounds of the closed-loop checks; ``teleop demo`` exits
non-zero when a metric that applies is outside them.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from sim_hw.gravity import GravityModel
from sim_hw.kraft_urdf import kraft_urdf_path
from sim_hw.slave_site import SLAVE_HOME_Q
from teleop_core.euler_params import relative_unchecked
from teleop_core.kinematics import slave_arm
from teleop_core.metrics import MetricsContext, compute_metrics
from teleop_core.stability import lyapunov
from teleop_records.records import Records

__all__ = [
    "THRESHOLDS",
    "UNITS",
    "build_summary",
    "check_thresholds",
    "format_value",
    "lyapunov_series",
    "write_summary",
]

#: metric → (bound, "max"): the metric must be ≤ bound.
THRESHOLDS: dict[str, float] = {
    "position_rms_mm": 2.0,
    "orientation_rms": 0.005,
    "force_reflection_error_pct": 5.0,
    "elbow_rms_mm": 20.0,
    "lyapunov_max_increase": 0.02,
}


#: The unit of each metric, printed beside it (``orientation_rms`` is |δε̂|, eq. 15: the
#: sine of half the angle, ≈ half the angle in rad for small errors).
UNITS: dict[str, str] = {
    "position_rms_mm": "mm",
    "orientation_rms": "|δε̂| (≈ rad/2)",
    "force_reflection_error_pct": "%",
    "max_abs_torque_master": "N·m",
    "max_abs_torque_slave": "N·m",
    "elbow_rms_mm": "mm",
    "lyapunov_max_increase": "J",
}


def metrics_context(config) -> MetricsContext:
    model = slave_arm()
    elbow = config.control.elbow_target_m
    if elbow is None:
        elbow = model.elbow_position(SLAVE_HOME_Q)
    return MetricsContext(
        force_scale=config.control.gains.alpha * config.mapping.scale,
        R_slave_master=config.mapping.mapping().R_slave_master,
        slave_model=model,
        elbow_target_m=np.asarray(elbow, dtype=float),
        elbow_gain=config.control.gains.k_elb,
    )


def lyapunov_series(rec: Records, config, ticks: np.ndarray) -> np.ndarray:
    """L (eq. 46) at ``ticks``: kinetic energies from each arm's own mass matrix (a pybullet
    kinematic copy), coupling and elbow potentials; the hand term is absent (let go)."""
    a = rec.arrays
    gains = config.control.gains
    ctx = metrics_context(config)
    master_dyn = GravityModel(kraft_urdf_path(), (0.0, 0.0, 0.0))
    slave_dyn = GravityModel.for_slave(config.slave_site)
    out = np.empty(ticks.size)
    k_elb = ctx.slave_model.elbow_joint
    try:
        for i, k in enumerate(ticks):
            eps_m, eps_s = a["eps_m"][k], a["eps_s"][k]
            if float(eps_m @ eps_s) < 0.0:
                eps_s = -eps_s
            d = relative_unchecked(eps_m, eps_s)
            e = np.concatenate([a["x_s"][k] - a["x_m"][k], d[:3]])
            elbow = ctx.slave_model.compute(a["q_s"][k]).p_base_joint[k_elb]
            terms = lyapunov(
                a["qd_m"][k], master_dyn.mass_matrix(a["q_m"][k]),
                a["qd_s"][k], slave_dyn.mass_matrix(a["q_s"][k]),
                e, gains.master_gains.kp, gains.alpha,
                e_elb=ctx.elbow_target_m - elbow, K_pselb=gains.k_elb,
            )
            out[i] = terms.total
    finally:
        master_dyn.close()
        slave_dyn.close()
    return out


def _max_rise(values: np.ndarray) -> float:
    return float(np.max(values - np.minimum.accumulate(values)))


def loop_stats(name: str, compute_ns, period_ns=None, deadline_ns=None) -> dict:
    c = np.asarray(compute_ns, dtype=float) / 1e3
    p = None if period_ns is None else np.asarray(period_ns, dtype=float) / 1e3
    return {
        "ticks": int(c.size),
        "period_p50_us": None if p is None else float(np.percentile(p, 50)),
        "period_p99_us": None if p is None else float(np.percentile(p, 99)),
        "compute_p50_us": float(np.percentile(c, 50)) if c.size else None,
        "deadline_misses": None if p is None or deadline_ns is None
        else int(np.sum(p > deadline_ns / 1e3)),
    }


#: The phase label the metrics see at ticks a service skipped (``Records.present``): no
#: metric's phase, so their zero-filled fields enter none (in realtime a skipped
#: controller tick left x = 0 in the rows, and L jumped by ~150 J at each).
MISSING_PHASE = "missing"


def build_summary(rec: Records, config, loops: dict, rejected: dict | None = None) -> dict:
    phase = np.where(rec.present, rec.phase, MISSING_PHASE)
    release = np.nonzero(phase == "release")[0]
    rise = None
    if release.size > 1:
        rise = _max_rise(lyapunov_series(rec, config, release))
    metrics = compute_metrics(rec.arrays, phase, metrics_context(config), rise)
    return {
        "motion": config.run.motion,
        "clock": config.run.clock,
        "ticks": rec.n,
        "missing_ticks": int(np.count_nonzero(~rec.present)),  # left out of every metric
        "metrics": metrics,
        "loops": loops,
        "rejected": rejected or {},
        "states": [{"tick": t.tick, "side": t.side, "change": t.change} for t in rec.transitions],
    }


def check_thresholds(summary: dict) -> list[str]:
    """Human-readable failures: every applicable metric above its bound."""
    failures = []
    for name, bound in THRESHOLDS.items():
        value = summary["metrics"].get(name)
        if value is not None and not value <= bound:
            failures.append(f"{name} = {value:.4g} > {bound}")
    return failures


def format_value(value, missing: str = "—") -> str:
    """A metric or figure for tables and pages: 4 significant digits, ``missing`` for None."""
    if value is None:
        return missing
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def write_summary(summary: dict, path: str | Path) -> None:
    Path(path).write_text(json.dumps(summary, indent=2, sort_keys=False) + "\n")
