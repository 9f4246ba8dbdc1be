"""Bounds of the configuration fields that live in other packages' models, checked over the
assembled :class:`teleop_config.cell.CellConfig`.

The section models (``teleop_core``, ``sim_hw``, ``services.faults``, ``teleop_records``)
check their own types and signs; what they do not check is done here, once, over the whole
validated tree:

* **every float is finite** (``inf`` and ``nan`` mean nothing anywhere in the config; a TOML
  ``inf``, a JSON ``Infinity``, a string ``"nan"`` and ``TELEOP__...=inf`` all arrive here);
* **every number has a bound that means something** (:data:`RULES`, first match wins; each
  says why). Counts of ticks scale with ``run.rate_hz``; a field's bound would rather live in
  its own model, and these are the bounds proposed to those models' owners;
* a few strings (host names, memory limits) have a form.

:func:`check` returns one line per violation, each ``<dotted.path>: ...`` naming the field.
:func:`leaves` walks a model into ``(path, value)`` pairs (tests use it to show that every
numeric field is covered by a rule).
"""

from __future__ import annotations

import fnmatch
import math
import re
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel

__all__ = ["MAX_RUN_TICKS", "MAX_WAIT_S", "RULES", "Bound", "Text", "check", "leaves",
           "rule_for"]

#: The longest run: an hour at 1 kHz. The orchestrator and the reference loop hold a run's
#: records in memory (about 750 bytes a tick: 2.7 GB), so a longer run cannot be held.
MAX_RUN_TICKS = 3_600_000
#: The longest wait, delay or duration inside a run: a minute. A delay of a minute is no
#: longer teleoperation, and a timeout of a minute is already far beyond any healthy wait.
MAX_WAIT_S = 60.0
#: Translational stiffness: an explicit 1 kHz loop stabilises k < m (2 / T)^2, i.e. 1e6 N/m
#: for an effective mass of 0.25 kg at T = 1 ms (the arms' tools are heavier).
MAX_STIFFNESS_N_PER_M = 1.0e6
#: Translational damping: explicit damping is stable for b < 2 m / T (1e4 N·s/m: 5 kg at 1 ms).
MAX_DAMPING_N_S_PER_M = 1.0e4
#: Rotational stiffness and damping, the same limits for rotational inertias of ~0.01 kg m².
MAX_STIFFNESS_NM = 1.0e4
MAX_DAMPING_NM_S = 1.0e3
#: Lengths and positions: both arms reach less than 1.5 m from their bases; 10 m is nowhere.
MAX_LENGTH_M = 10.0


def _minute_of_ticks(cfg) -> float:
    return MAX_WAIT_S * cfg.run.rate_hz


def _run_seconds(cfg) -> float:
    return MAX_RUN_TICKS / cfg.run.rate_hz


def _nyquist(cfg) -> float:
    return 0.5 * cfg.run.rate_hz


def _hold_bandwidth(cfg) -> float:
    return float(cfg.run.rate_hz)


@dataclass(frozen=True)
class Bound:
    """``lo <= x <= hi`` (``lo < x`` with ``lo_open``); ``hi`` may depend on the config
    (``hi_text`` then says how); ``magnitude``: the bound is on ``|x|``."""

    lo: float | None
    hi: float | Callable[[Any], float]
    why: str
    lo_open: bool = False
    hi_text: str | None = None
    magnitude: bool = False

    def violation(self, value: float, cfg) -> str | None:
        hi = self.hi(cfg) if callable(self.hi) else self.hi
        x = abs(value) if self.magnitude else value
        low_ok = self.lo is None or (x > self.lo if self.lo_open else x >= self.lo)
        if low_ok and x <= hi:
            return None
        hi_s = f"{hi:g}" + (f" ({self.hi_text})" if self.hi_text else "")
        if self.magnitude:
            rng = f"|x| <= {hi_s}"
        else:
            lo_s = "" if self.lo is None else f"{self.lo:g} {'<' if self.lo_open else '<='} "
            rng = f"{lo_s}x <= {hi_s}"
        return f"{value!r} is out of bounds: {rng}; {self.why}"


@dataclass(frozen=True)
class Text:
    """A string of the form ``pattern`` (a regular expression, matched in full)."""

    pattern: str
    why: str
    max_length: int = 255

    def violation(self, value: str, cfg) -> str | None:
        if len(value) <= self.max_length and re.fullmatch(self.pattern, value):
            return None
        return f"{value!r} is not valid: {self.why}"


def _ticks(why: str) -> Bound:
    return Bound(0, _minute_of_ticks, why, hi_text="a minute of ticks, 60 x run.rate_hz")


_RUN_TICK = Bound(0, MAX_RUN_TICKS, "a tick of the longest run (an hour at 1 kHz; longer runs "
                  "cannot hold their records in memory)")
_RUN_S = Bound(0, _run_seconds, "a time of the longest run", hi_text="MAX_RUN_TICKS / rate_hz")
_WAIT_MS = Bound(0, MAX_WAIT_S * 1e3, "a delay of more than a minute is no teleoperation")
_PROBABILITY = Bound(0.0, 1.0, "a probability")
_FRACTION = Bound(0.0, 1.0, "a fraction of the joint's torque limit")
_STIFF = Bound(0.0, MAX_STIFFNESS_N_PER_M, "beyond 1e6 N/m an explicit 1 kHz loop is unstable")
_DAMP = Bound(0.0, MAX_DAMPING_N_S_PER_M, "beyond 1e4 N·s/m explicit damping at 1 kHz is "
              "unstable")
_ROT_STIFF = Bound(0.0, MAX_STIFFNESS_NM, "beyond 1e4 N·m an explicit 1 kHz loop is unstable")
_ROT_DAMP = Bound(0.0, MAX_DAMPING_NM_S, "beyond 1e3 N·m·s explicit damping at 1 kHz is "
                  "unstable")
_JOINT_DAMP = Bound(0.0, 100.0, "N·m·s/rad: beyond 100 the light wrist joints' explicit "
                    "damping at 1 kHz is unstable")
_POSITION = Bound(None, MAX_LENGTH_M, "metres from the base: neither arm reaches 10 m",
                  magnitude=True)
_LENGTH = Bound(0.0, MAX_LENGTH_M, "metres: neither arm reaches 10 m")
_ANGLE = Bound(None, 360.0, "degrees: one turn", magnitude=True)
_SEED = Bound(0, (1 << 63) - 1, "a seed is a non-negative 64-bit signed integer")
_HOST = Text(r"[A-Za-z0-9]([A-Za-z0-9.\-]*[A-Za-z0-9])?|\[?[0-9A-Fa-f:.]+\]?",
             "a host name or an IP address (letters, digits, '.', '-', ':')")

#: ``(path pattern, rule)``: a pattern is matched segment by segment (``*`` is one segment;
#: list and tuple items are their index). First match wins.
RULES: list[tuple[str, Bound | Text]] = [
    # control (teleop_core.control)
    ("control.gains.alpha", Bound(0.0, 10.0, "the master's gains are alpha times the slave's; "
                                  "beyond 10 the lighter master saturates its limits",
                                  lo_open=True)),
    ("control.gains.*.stiffness_n_per_m.*", _STIFF),
    ("control.gains.*.stiffness_nm.*", _ROT_STIFF),
    ("control.gains.*.damping_n_s_per_m.*", _DAMP),
    ("control.gains.*.damping_nm_s.*", _ROT_DAMP),
    ("control.gains.elbow_stiffness_n_per_m.*", _STIFF),
    ("control.gains.joint_damping_nm_s_per_rad", _JOINT_DAMP),
    ("control.*_limits.max_force_n", Bound(0.0, 1e4, "N: beyond any arm's actuators (the "
                                           "joint torque limits clip far below)", lo_open=True)),
    ("control.*_limits.max_orientation_torque_nm", Bound(0.0, 1e3, "N·m: beyond any arm's "
                                                         "actuators", lo_open=True)),
    ("control.*_limits.velocity_limit_scale", Bound(0.0, 10.0, "a multiple of the joints' "
                                                    "rated speeds", lo_open=True)),
    ("control.*_limits.velocity_damping_nm_s_per_rad", _JOINT_DAMP),
    ("control.preload_fractions.*", _FRACTION),
    ("control.elbow_target_m.*", _POSITION),
    ("control.force_feedback_gain", Bound(0.0, 10.0, "k_f: beyond 10 the master pushes the "
                                          "operator harder than the wall pushes the slave")),
    ("control.passivity.max_damping_n_s_per_m", _DAMP),
    ("control.passivity.budget_cap_j", Bound(0.0, 100.0, "J: the arms' kinetic energy is "
                                             "below 10 J", lo_open=True)),
    ("control.zones.margin_m", Bound(0.0, 1.0, "m: a band wider than a metre covers the "
                                     "workspace")),
    ("control.zones.*_stiffness_n_per_m", _STIFF),
    ("control.zones.*_damping_n_s_per_m", _DAMP),
    ("control.zones.zones.*.point_m.*", _POSITION),
    ("control.zones.zones.*.center_m.*", _POSITION),
    ("control.zones.zones.*.normal.*", Bound(None, 1e3, "a direction (normalised)",
                                             magnitude=True)),
    ("control.zones.zones.*.half_extents_m.*", _LENGTH),
    ("control.zones.zones.*.radius_m", _LENGTH),
    ("control.zones.zones.*.rotation_rpy_deg.*", _ANGLE),
    # mapping
    ("mapping.scale", Bound(0.01, 100.0, "beyond 1:100 either way one arm's workspace is a "
                            "point of the other's")),
    ("mapping.rotation_rpy_deg.*", _ANGLE),
    # safety (teleop_core.safety.state_machine.SafetyConfig)
    ("safety.stale_ticks", _ticks("a watchdog longer than a minute is none")),
    ("safety.fade_ticks", _ticks("a fade longer than a minute leaves the operator pushing")),
    ("safety.ramp_ticks", _ticks("a ramp longer than a minute never engages in a run")),
    ("safety.confirm_ticks", _ticks("a confirmation longer than a minute never comes")),
    ("safety.*_ticks", _ticks("a wait of the safety machine longer than a minute never "
                              "ends in a run")),
    ("safety.*_tolerance_m", Bound(0.0, 1.0, "m: a tolerance beyond the workspace "
                                   "engages anywhere", lo_open=True)),
    ("safety.*_tolerance_eps", Bound(0.0, 1.0, "|δε| <= 1: beyond 1 it engages at any "
                                     "orientation", lo_open=True)),
    ("safety.hold_bandwidth_rad_per_s",
     Bound(0.0, _hold_bandwidth, "ω T <= 1: a stiffer hold impedance is not stable in the "
           "explicit control loop", lo_open=True, hi_text="run.rate_hz rad/s")),
    ("safety.hold_damping_ratio", Bound(0.0, 10.0, "ζ: beyond 10 the hold's damping 2ζωM "
                                        "exceeds what the loop integrates stably")),
    # sites (sim_hw)
    ("*_site.physics.physics_step_s", Bound(0.0, 0.01, "s", lo_open=True)),
    ("*_site.physics.control_period_s", Bound(0.0, 0.1, "s", lo_open=True)),
    ("*_site.physics.gravity_m_per_s2.*", Bound(None, 100.0, "m/s²: 10 g", magnitude=True)),
    ("*_site.physics.solver_iterations", Bound(1, 1000, "Bullet solver iterations")),
    ("*_site.physics.link_damping", Bound(0.0, 1.0, "Bullet's velocity damping coefficient")),
    ("master_site.friction.actuator_deadband_fraction", _FRACTION),
    ("master_site.friction.stiction_fraction", _FRACTION),
    ("master_site.friction.kinetic_ratio", _FRACTION),
    ("master_site.friction.actuator_deadband_nm.*", Bound(0.0, 1e3, "N·m: beyond any joint's "
                                                          "torque limit")),
    ("master_site.friction.static_nm.*", Bound(0.0, 1e3, "N·m: beyond any joint's torque "
                                               "limit")),
    ("master_site.friction.unactuated_static_nm", Bound(0.0, 100.0, "N·m")),
    ("master_site.friction.viscous_nm_s_per_rad", _JOINT_DAMP),
    ("master_site.friction.stick_velocity_rad_per_s", Bound(0.0, 10.0, "rad/s: the joints' "
                                                            "rated speeds", lo_open=True)),
    ("master_site.hand.stiffness_n_per_m", _STIFF),
    ("master_site.hand.damping_n_s_per_m", _DAMP),
    ("master_site.hand.rot_stiffness_nm_per_rad", _ROT_STIFF),
    ("master_site.hand.rot_damping_nm_s_per_rad", _ROT_DAMP),
    ("slave_site.environment.*_range_m.*", _POSITION),
    ("slave_site.environment.*_thickness_m", _LENGTH),
    ("slave_site.environment.table_top_z_m", _POSITION),
    ("slave_site.environment.wall_x_m", _POSITION),
    ("slave_site.environment.wall_top_z_m", _POSITION),
    ("slave_site.environment.contact_stiffness_n_per_m", _STIFF),
    ("slave_site.environment.contact_damping_n_s_per_m", _DAMP),
    ("slave_site.environment.lateral_friction", Bound(0.0, 10.0, "a friction coefficient")),
    ("slave_site.ft_sensor.noise_std_n", Bound(0.0, 100.0, "N")),
    ("slave_site.ft_sensor.noise_std_nm", Bound(0.0, 10.0, "N·m")),
    ("slave_site.ft_sensor.seed", _SEED),
    ("slave_site.ft_sensor.lowpass_cutoff_hz",
     Bound(0.0, _nyquist, "a cutoff above the Nyquist frequency filters nothing",
           lo_open=True, hi_text="run.rate_hz / 2")),
    ("slave_site.tool_tip_length_m", Bound(0.0, 1.0, "m")),
    ("slave_site.tool_tip_radius_m", Bound(0.0, 0.5, "m", lo_open=True)),
    ("slave_site.joint_damping_nm_s_per_rad", _JOINT_DAMP),
    # recorder (teleop_records.sink_config.SinkConfig)
    ("recorder.sinks.bind", _HOST),
    ("recorder.sinks.*_port", Bound(1, 65535, "a TCP port")),
    ("recorder.sinks.memory_limit", Text(r"\d+(\.\d+)?(%|[KMGT]i?B|B)?",
                                         "a size such as '25%', '2GB' or '512MiB'")),
    # impairments (services.faults)
    ("impairments.*.seed", _SEED),
    ("impairments.*.start_tick", _RUN_TICK),
    ("impairments.*.end_tick", _RUN_TICK),
    ("impairments.*.at_tick", _RUN_TICK),
    ("impairments.*.down_ticks", _RUN_TICK),
    ("impairments.*.start_s", _RUN_S),
    ("impairments.*.end_s", _RUN_S),
    ("impairments.*.at_s", _RUN_S),
    ("impairments.*.duration_s", Bound(0.0, MAX_WAIT_S, "s: a freeze longer than a minute "
                                       "is a kill", lo_open=True)),
    ("impairments.*.*_ticks", _ticks("a delay of more than a minute is no teleoperation")),
    ("impairments.*.*_ms", _WAIT_MS),
    ("impairments.*.probability", _PROBABILITY),
    ("impairments.*.p", _PROBABILITY),
    ("impairments.*.r", _PROBABILITY),
    ("impairments.*.loss_*", _PROBABILITY),
    ("impairments.*.copies", Bound(1, 16, "copies of one message (each is a message more)")),
    ("impairments.*.bits", Bound(1, 32, "bits flipped in one message")),
    ("impairments.*.max_messages_per_s", Bound(0.0, 1e6, "messages/s: a stream carries one a "
                                               "tick", lo_open=True)),
    ("impairments.*.max_bytes_per_s", Bound(0.0, 1.25e9, "bytes/s: a 10 Gb/s link",
                                            lo_open=True)),
    ("impairments.*.burst_messages", _ticks("a burst is at most a minute of messages")),
]


def rule_for(path: str) -> Bound | Text | None:
    """The first rule of :data:`RULES` whose pattern matches ``path``."""
    parts = path.split(".")
    for pattern, rule in RULES:
        pat = pattern.split(".")
        if len(pat) == len(parts) and all(fnmatch.fnmatchcase(p, q)
                                           for p, q in zip(parts, pat, strict=True)):
            return rule
    return None


def leaves(value, path: str = "") -> Iterator[tuple[str, Any]]:
    """``(dotted path, value)`` of every scalar in a model tree (items by index, dicts by
    key); ``None`` values are left out."""
    if isinstance(value, BaseModel):
        for name in type(value).model_fields:
            yield from leaves(getattr(value, name), f"{path}.{name}" if path else name)
    elif isinstance(value, list | tuple):
        for i, item in enumerate(value):
            yield from leaves(item, f"{path}.{i}")
    elif isinstance(value, dict):
        for key, item in value.items():
            yield from leaves(item, f"{path}.{key}")
    elif value is not None:
        yield path, value


#: Subtrees whose numbers belong to someone else (Zenoh checks its own configuration) or
#: that :class:`teleop_config.cell` bounds itself: only finiteness is checked there.
_OWN = ("transport.json5_overrides.", "run.", "recorder.batch_ticks", "recorder.recording_id",
        "recorder.sinks.rrd_path", "cell", "transport.")


def check(cfg) -> list[str]:
    """One ``<path>: ...`` line per field of ``cfg`` (a CellConfig) that is not finite or out
    of its bound (see the module docstring)."""
    problems = []
    for path, value in leaves(cfg):
        if isinstance(value, bool):
            continue
        if isinstance(value, float) and not math.isfinite(value):
            problems.append(f"{path}: must be a finite number, got {value!r}")
            continue
        if path.startswith(_OWN):
            continue
        if not isinstance(value, int | float | str):
            continue
        rule = rule_for(path)
        if rule is None:
            continue
        if isinstance(rule, Text) != isinstance(value, str):
            continue
        problem = rule.violation(value, cfg)
        if problem is not None:
            problems.append(f"{path}: {problem}")
    return problems
