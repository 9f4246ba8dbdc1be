"""Entity paths and timelines of a teleop recording (the contract between the writer,
:class:`dashboards.recorder.sink.RerunSink`, and its readers, ``dashboards/``).

Two spaces, because the two sites have separate worlds: ``/master`` (the master's base frame)
and ``/slave`` (the slave's base frame, which is also the common frame of the coupling).
Every per-tick record field (``teleop_records.records.record_fields``) is stored losslessly as
float64 :class:`rerun.Scalars` under ``/records/<field>`` (a field whose force and torque
halves differ in meaning is split into two entities, see :data:`FIELD_ENTITIES`);
``docs/recording.md`` lists everything.
"""

from __future__ import annotations

__all__ = [
    "FIELD_ENTITIES",
    "TIMELINE_SIM",
    "TIMELINE_TICK",
    "TIMELINE_WALL",
    "field_entity",
    "joint_path",
    "loop_path",
    "rejection_path",
]

#: Sequence timeline: the lockstep tick number.
TIMELINE_TICK = "tick"
#: Duration timeline: tick × control period (s).
TIMELINE_SIM = "sim_time"
#: Timestamp timeline: when the recorder received the rows (or the stamp it was given).
TIMELINE_WALL = "wall_time"

MASTER = "/master"
SLAVE = "/slave"
MASTER_MOUNT = "/master/mount"
SLAVE_MOUNT = "/slave/mount"
MASTER_TF_STATIC = "/master/tf_static"
SLAVE_TF_STATIC = "/slave/tf_static"
#: Prefix of the URDF link frames of each arm (named transform frames).
MASTER_FRAME_PREFIX = "master/"
SLAVE_FRAME_PREFIX = "slave/"
OPERATOR_TARGET = "/master/operator_target"
TOOL_SLAVE = "/slave/tools/slave"
TOOL_MASTER = "/slave/tools/master"
ENVIRONMENT = "/slave/environment"

RECORDS = "/records"
PHASE = "/records/phase"
STATE_MASTER = "/states/master"
STATE_SLAVE = "/states/slave"
STATE_PHASE = "/states/phase"

#: Derived plots (``columns.derived_columns``); the error plots only on engaged ticks.
#: [|x_s − x_m|, Δx, Δy, Δz] in mm.
POSITION_ERROR = "/plots/position_error_mm"
#: [|δε̂|, δε̂1, δε̂2, δε̂3] (eq. 15, unitless: |δε̂| = sin(θ/2)).
ORIENTATION_ERROR = "/plots/orientation_error"
#: θ = 2·asin|δε̂|, the angle between the two tool orientations, in degrees.
ORIENTATION_ANGLE = "/plots/orientation_error_deg"
#: [|F_hand|, α·s·|F_contact|] in N.
FORCE_NORMS = "/plots/force_norms"

EVENTS = "/events"
TRANSITIONS = "/events/transitions"
REJECTIONS = "/events/rejections"
RECORDER_LOG = "/events/recorder"
GAP_TICKS = "/stats/recorder/gap_ticks"
LYAPUNOV = "/stats/lyapunov"
LOOPS = "/stats/loops"
REJECTION_COUNTS = "/stats/rejections"
CONFIG = "/run/config"

#: Record field → ((entity path, first column, end column), ...).
FIELD_ENTITIES: dict[str, tuple[tuple[str, int, int | None], ...]] = {
    "e_s": (("/records/e_s/dx", 0, 3), ("/records/e_s/deps", 3, 6)),
    "wrench_s": (("/records/wrench_s/force", 0, 3), ("/records/wrench_s/torque", 3, 6)),
    "hand_wrench_m": (
        ("/records/hand_wrench_m/force", 0, 3),
        ("/records/hand_wrench_m/torque", 3, 6),
    ),
}


def field_entity(name: str) -> tuple[tuple[str, int, int | None], ...]:
    """Where record field ``name`` is stored: ``((path, start, stop), ...)`` column slices."""
    return FIELD_ENTITIES.get(name, ((f"{RECORDS}/{name}", 0, None),))


def joint_path(side: str, joint: str) -> str:
    """Entity carrying the animated transform of one URDF joint (named frames)."""
    return f"/{side}/joints/{joint}"


def loop_path(name: str, quantity: str) -> str:
    """``/stats/loops/<loop>/<period_us|compute_us>``."""
    return f"{LOOPS}/{name}/{quantity}"


def rejection_path(service: str, reason: str) -> str:
    """``/stats/rejections/<service>/<reason>``: cumulative count of rejected messages."""
    return f"{REJECTION_COUNTS}/{service}/{reason}"
