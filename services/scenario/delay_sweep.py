"""Contact with the stiff wall under round-trip delay, with and without the passivity layer.

Each point runs the ``wall_contact`` operator in the deterministic in-process lockstep loop
(:func:`services.local.run_reference`: the same nodes as the networked services, records
bit-identical to theirs) with a symmetric one-way delay of ``rtt/2`` ticks, and measures
over the last second of the hold phase:

* contact force: mean, standard deviation (the oscillation), maximum over the whole run;
* the largest slave joint torque;
* force reflection: the force the operator's hand holds on the master against the ideal
  ``(α + k_f) s |F_contact|`` (eq. 31 with the position scale ``s`` and the force feedback
  gain ``k_f``), as a relative error;
* position drift: the master-slave tracking error in the common frame, minus the same
  quantity at the smallest delay of the sweep (the passivity controller's price);
* the energy the passivity controllers dissipated.

A point is *stable* when the force's standard deviation stays below ``STABLE_STD_N`` and its
maximum below ``BOUND_N``. ``python -m services.scenario.delay_sweep`` prints the table and
writes the plot (docs/passivity.md shows both).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from services.local import run_reference
from teleop_config.cell import load_config

__all__ = ["BOUND_N", "STABLE_STD_N", "DelayPoint", "run_point", "sweep", "threshold_ms"]

#: Oscillation criterion: std of the contact force over the window (N).
STABLE_STD_N = 1.0
#: Boundedness criterion: largest contact force of the run (N).
BOUND_N = 45.0
#: Window of the measurement: ticks from here to the end of wall_contact (the hold phase).
WINDOW_FROM_TICK = 6000


@dataclass(frozen=True)
class DelayPoint:
    rtt_ms: float
    passivity: bool
    force_feedback_gain: float
    force_mean_n: float
    force_std_n: float
    force_max_n: float
    slave_torque_max_nm: float
    reflection_error: float
    tracking_error_mm: float
    dissipated_j: float

    @property
    def stable(self) -> bool:
        return self.force_std_n < STABLE_STD_N and self.force_max_n < BOUND_N

    def row(self) -> dict:
        return {**asdict(self), "stable": self.stable}


def overrides(rtt_ms: float, passivity: bool, force_feedback_gain: float = 0.0) -> dict:
    """Config overrides of one point (1 kHz: one tick per millisecond)."""
    one_way = max(1, round(rtt_ms / 2.0))
    return {
        "run.motion": "wall_contact",
        "run.delay_ticks": one_way,
        "safety.stale_ticks": 2 * one_way + 20,
        "control.passivity.enabled": passivity,
        "control.force_feedback_gain": force_feedback_gain,
    }


def run_point(rtt_ms: float, passivity: bool, force_feedback_gain: float = 0.0,
              extra: dict | None = None) -> DelayPoint:
    """Run one point of the sweep (about 7 s of simulated time)."""
    config = load_config(None, {**overrides(rtt_ms, passivity, force_feedback_gain),
                                **(extra or {})})
    rec = run_reference(config).records
    a = rec.arrays
    force = np.linalg.norm(a["wrench_s"][:, :3], axis=1)
    w = slice(WINDOW_FROM_TICK, rec.n)
    felt = np.linalg.norm(a["hand_wrench_m"][w, :3], axis=1)
    k_f = config.control.force_feedback_gain
    ideal = (config.control.gains.alpha + k_f) * config.mapping.scale * force[w]
    tracking = np.linalg.norm(a["x_s"][w] - a["x_m"][w], axis=1) * 1000.0
    dissipated = a["passivity_m"][:, 4].sum() + a["passivity_s"][:, 4].sum()
    return DelayPoint(
        rtt_ms=float(rtt_ms),
        passivity=passivity,
        force_feedback_gain=float(force_feedback_gain),
        force_mean_n=float(force[w].mean()),
        force_std_n=float(force[w].std()),
        force_max_n=float(force.max()),
        slave_torque_max_nm=float(np.abs(a["tau_s"]).max()),
        reflection_error=float(abs(felt.mean() - ideal.mean()) / max(ideal.mean(), 1e-9)),
        tracking_error_mm=float(tracking.mean()),
        dissipated_j=float(dissipated),
    )


def sweep(rtts_ms, passivity_options=(False, True), force_feedback_gain: float = 0.0,
          progress=None) -> list[DelayPoint]:
    points = []
    for passivity in passivity_options:
        for rtt in rtts_ms:
            points.append(run_point(rtt, passivity, force_feedback_gain))
            if progress is not None:
                progress(points[-1])
    return points


def threshold_ms(points: list[DelayPoint]) -> tuple[float | None, float | None]:
    """``(largest stable RTT below the first unstable one, first unstable RTT)``."""
    last_stable = None
    for p in sorted(points, key=lambda p: p.rtt_ms):
        if not p.stable:
            return last_stable, p.rtt_ms
        last_stable = p.rtt_ms
    return last_stable, None
