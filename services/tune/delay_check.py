"""The delay-margin check: the linear lockstep model of :mod:`teleop_core.stability.delay`
built from a cell's configuration, without and with the passivity layer.

Cases (axes of the common frame, masses at the home poses):

* ``free x|y|z``: the operator's hand on the master, the slave in free space;
* ``wall x``: the slave against the wall's soft contact along its normal (x), when the site
  has a wall, with the force-sensor feedback ``control.force_feedback_gain`` (Fig. 6a) and
  the sensor's low-pass;
* ``free x|y|z, rot. free``: the lighter Cartesian masses with the orientation unconstrained
  (a sensitivity case: the real 6-D coupling holds the orientation only through its gains).

The check passes when the configured round trip is below the smallest margin of all cases, or
when the
passivity layer is on: the TDPA's passivity controllers keep the energy leaving each port of
the communication two-port at most the energy that entered the other one, so the delayed
channel cannot generate energy and the linear margin does not bound it.
"""

from __future__ import annotations

from dataclasses import asdict

from services.tune.checks import Check
from services.tune.plant import AxisPlant
from teleop_core.stability.delay import AxisLoop, SideAxis
from teleop_core.stability.delay_margin import delay_margin

__all__ = ["axis_loop", "configured_rtt_ticks", "delay_check", "passivity_enabled"]

CURVE_RTTS_MS = (0.0, 10.0, 20.0, 50.0, 100.0, 200.0)
PASSIVE = "unbounded (passive by construction)"
TRANSPARENCY_COST = (
    "the passivity controllers add damping whenever a side would release more energy than "
    "the other put in, more often as the delay grows: free motion feels more viscous, "
    "contact feels softer, the force the operator holds departs from α·s·F and the slave "
    "drifts from the master (docs/passivity.md measures both in contact)"
)


def passivity_enabled(config) -> bool:
    """``config.control.passivity.enabled`` (False while the layer is not configured)."""
    return bool(getattr(getattr(config.control, "passivity", None), "enabled", False))


def configured_rtt_ticks(config) -> int:
    """Round trip of the cell in ticks: ``run.delay_ticks`` each way, plus the worst
    case of the split-rate hold each way (``run.pose_period_ticks − 1``:
    :mod:`services.nodes.pose_schedule`), plus the fixed ``delay`` impairments on the two
    pose streams (jitter and timed windows ignored)."""
    rate = config.run.rate_hz
    extra = 0
    for imp in config.impairments:
        if getattr(imp, "kind", None) == "delay" and imp.stream in ("master/pose",
                                                                    "slave/pose"):
            extra += imp.delay_ticks or round(imp.delay_ms * rate / 1000.0)
    return 2 * (config.run.delay_ticks + config.run.pose_period_ticks - 1) + extra


def axis_loop(p: AxisPlant, wall: bool, rotation_free: bool = False,
              integrator: str = "semi_implicit") -> AxisLoop:
    """The :class:`AxisLoop` of one case."""
    mm = p.master_mass_rotation_free_kg if rotation_free else p.master_mass_kg
    ms = p.slave_mass_rotation_free_kg if rotation_free else p.slave_mass_kg
    master = SideAxis(mm, p.hand_stiffness_n_per_m,
                      p.hand_damping_n_s_per_m + p.master_viscous_n_s_per_m,
                      substeps=p.substeps_master)
    slave = SideAxis(ms, 0.0, p.slave_joint_damping_n_s_per_m,
                     p.wall_stiffness_n_per_m if wall else 0.0,
                     p.wall_damping_n_s_per_m if wall else 0.0, substeps=p.substeps_slave)
    return AxisLoop(master, slave, p.kp_master_n_per_m, p.kv_master_n_s_per_m,
                    p.kp_slave_n_per_m, p.kv_slave_n_s_per_m,
                    p.slave_controller_damping_n_s_per_m, p.period_s, integrator,
                    force_feedback_gain=p.force_feedback_gain if wall else 0.0,
                    sensor_lowpass_hz=p.sensor_lowpass_hz)


def _cases(plants: dict[str, AxisPlant]) -> list[tuple[str, str, bool, bool]]:
    """``(name, axis, wall, rotation_free)`` of every case."""
    cases = [(f"free {a}", a, False, False) for a in plants]
    if "x" in plants and plants["x"].wall_stiffness_n_per_m > 0.0:
        cases.append(("wall x", "x", True, False))
    return cases + [(f"free {a}, rot. free", a, False, True) for a in plants]


def _describe(name: str, res) -> str:
    if res.rtt_ms is not None:
        return f"{name} {res.rtt_ms:g} ms ({res.frequency_hz:.2g} Hz)"
    why = (f", delay-independent: loop gain ≤ {res.loop_gain_peak:.2g}"
           if res.loop_gain_peak < 1.0 else "")
    return f"{name} none ≤ {res.max_rtt_ms:g} ms{why}"


def delay_check(config, plants: dict[str, AxisPlant], max_rtt_ms: float = 1000.0) -> Check:
    """The delay check and its numbers (every case's margin and ρ samples); ``plants``: the
    :class:`AxisPlant` of each axis to check."""
    rtt = configured_rtt_ticks(config)
    period = next(iter(plants.values())).period_s
    rtt_ms = rtt * period * 1000.0
    cases, parts, margins = [], [], []
    for name, axis, wall, free_rot in _cases(plants):
        loop = axis_loop(plants[axis], wall, free_rot)
        res = delay_margin(loop, max_rtt_ms, (*CURVE_RTTS_MS, rtt_ms))
        cases.append({"case": name, "axis": axis, **asdict(res),
                      "radius_at_configured_rtt": dict(res.spectral_radius_by_rtt).get(rtt_ms),
                      "master": asdict(loop.master), "slave": asdict(loop.slave),
                      "slave_controller_damping_n_s_per_m": loop.slave_damping_n_s_per_m})
        parts.append(_describe(name, res))
        if res.rtt_ms is not None:
            margins.append((res.rtt_ms, name))
    smallest = min(margins) if margins else None
    passive = passivity_enabled(config)
    within = smallest is None or rtt_ms < smallest[0]
    status = "PASS" if passive or within else "FAIL"
    head = f"configured RTT {rtt_ms:g} ms; linear margin: " + "; ".join(parts)
    if passive:
        head += f". Passivity layer on: {PASSIVE}"
        acting = [name for ms, name in margins if ms <= rtt_ms]
        if acting:
            head += f"; it has to act at this RTT ({', '.join(acting)})"
    elif not within:
        head += f". RTT ≥ the {smallest[1]} margin"
    values = {
        "configured_rtt_ticks": rtt, "configured_rtt_ms": rtt_ms, "period_s": period,
        "max_rtt_ms": max_rtt_ms,
        "smallest_margin_ms": None if smallest is None else smallest[0],
        "smallest_margin_case": None if smallest is None else smallest[1],
        "cases": cases, "plants": {a: asdict(p) for a, p in plants.items()},
        "passivity": {"enabled": passive, "margin": PASSIVE if passive else None,
                      "transparency_cost": TRANSPARENCY_COST},
    }
    return Check("delay margin", status, head, values)
