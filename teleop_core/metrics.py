"""Summary metrics of a run, computed from its per-tick arrays alone.

The same functions serve the one-process reference, the networked demo and the report drawn
from a Rerun recording, so that "the metrics of the recording equal those the demo printed"
is a statement about one implementation. Inputs are the record arrays (see
``teleop_records.records.record_fields``) and the phase label of each tick.

* ``position_rms_mm``: RMS of |x_s − x_m| (common frame, same tick) over ``free`` ticks with
  both sides fully engaged.
* ``orientation_rms``: RMS of |δε̂| (eq. 15) over the same ticks.
* ``force_reflection_error_pct``: over the second half of the ``hold`` ticks,
  |R F_hand + α s F_contact| / |α s F_contact| · 100 with the mean hand force (master base
  frame, rotated into the common frame by ``R_slave_master``) and the mean F/T force; eq. (31)
  predicts F_hand = −α s F_contact for the operator holding the slave against the wall.
* ``max_abs_torque_master``/``_slave``: largest commanded joint torque (N·m).
* ``elbow_rms_mm``: RMS elbow error in the axes the redundancy term constrains.
* ``lyapunov_max_increase``: largest rise of L (eq. 46) above its running minimum after the
  operator let go (``release`` ticks), in J; computed by the caller, who has the mass
  matrices (see ``teleop_records.summary``).
Metrics that do not apply to a motion (no such phase) are ``None``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from teleop_core.euler_params import relative_batch
from teleop_core.kinematics.chain import ChainModel
from teleop_core.safety.states import SafetyState

__all__ = ["MetricsContext", "compute_metrics", "engaged_mask", "orientation_errors"]

ENGAGED = int(SafetyState.ENGAGED)


@dataclass(frozen=True)
class MetricsContext:
    """What the metrics need besides the arrays: the force scale α·s, the base rotation of
    the mapping, the slave model with its elbow target and gains."""

    force_scale: float
    R_slave_master: np.ndarray
    slave_model: ChainModel
    elbow_target_m: np.ndarray
    elbow_gain: np.ndarray


def engaged_mask(a: Mapping[str, np.ndarray]) -> np.ndarray:
    """Ticks where both sides are ENGAGED at full gain."""
    return (
        (a["state_m"] == ENGAGED) & (a["state_s"] == ENGAGED)
        & (a["gain_m"] >= 1.0) & (a["gain_s"] >= 1.0)
    )


def orientation_errors(eps_m: np.ndarray, eps_s: np.ndarray) -> np.ndarray:
    """|δε̂| (eq. 15, :func:`teleop_core.euler_params.relative_batch`) per row; invariant
    under q ≡ −q of either argument."""
    return np.linalg.norm(relative_batch(eps_m, eps_s)[:, :3], axis=1)


def _rms(x: np.ndarray) -> float | None:
    return None if x.size == 0 else float(np.sqrt(np.mean(x * x)))


def _force_reflection(a: Mapping[str, np.ndarray], phase: np.ndarray,
                      ctx: MetricsContext) -> float | None:
    hold = np.nonzero(phase == "hold")[0]
    if hold.size < 2:
        return None
    late = hold[hold.size // 2:]
    f_hand = ctx.R_slave_master @ a["hand_wrench_m"][late, :3].mean(axis=0)
    f_contact = ctx.force_scale * a["wrench_s"][late, :3].mean(axis=0)
    norm = float(np.linalg.norm(f_contact))
    if norm < 1e-9:
        return None
    return float(np.linalg.norm(f_hand + f_contact) / norm * 100.0)


def _elbow_rms(a: Mapping[str, np.ndarray], mask: np.ndarray, ctx: MetricsContext) -> float | None:
    axes = ctx.elbow_gain > 0.0
    if not axes.any() or not mask.any():
        return None
    k = ctx.slave_model.elbow_joint
    q = a["q_s"][mask]
    elbow = np.array([ctx.slave_model.compute(qi).p_base_joint[k] for qi in q])
    err = (ctx.elbow_target_m - elbow)[:, axes]
    return _rms(np.linalg.norm(err, axis=1) * 1000.0)


def compute_metrics(
    a: Mapping[str, np.ndarray],
    phase: np.ndarray,
    ctx: MetricsContext,
    lyapunov_max_increase: float | None = None,
) -> dict[str, float | None]:
    """The summary metrics of one run (see the module docstring)."""
    engaged = engaged_mask(a)
    free = engaged & (phase == "free")
    pos = np.linalg.norm(a["x_s"][free] - a["x_m"][free], axis=1) * 1000.0
    ori = orientation_errors(a["eps_m"][free], a["eps_s"][free])
    return {
        "position_rms_mm": _rms(pos),
        "orientation_rms": _rms(ori),
        "force_reflection_error_pct": _force_reflection(a, phase, ctx),
        "max_abs_torque_master": float(np.abs(a["tau_m"]).max()),
        "max_abs_torque_slave": float(np.abs(a["tau_s"]).max()),
        "elbow_rms_mm": _elbow_rms(a, engaged, ctx),
        "lyapunov_max_increase": lyapunov_max_increase,
    }
