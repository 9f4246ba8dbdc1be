"""The teleop dashboard: a Rerun blueprint built from one small function per view.

Top row: the two sites side by side, each in its own 3D view because the master's and the
slave's bases are separate worlds: the Kraft master with the operator's target (master base
frame), and the iiwa slave with the table, the wall, its tool frame and the master's tool
mapped into the common frame. Bottom: a grid where what the mission names is visible
without a click — position error (mm), δε̂ (eq. 15), operator force against the scaled
contact force, safety states, both sides' joint torques, loop timing — and one tab group
for the rest (orientation angle, hand and contact force components, gains, Lyapunov value,
peer sample age, the text log of transitions, rejections and recorder events). Every
view's name says its unit (and frame); every series is named and coloured
(:mod:`dashboards.recorder.series`); the time axis is ``sim_time`` in seconds.

Entity paths come from :mod:`dashboards.recorder.paths`; the blueprint is sent inside the
recording by ``RerunSink(..., blueprint=teleop_blueprint())``.
"""

from __future__ import annotations

import rerun.blueprint as rrb

from dashboards.recorder import paths

__all__ = [
    "contact_force_view",
    "event_log_view",
    "force_view",
    "gains_view",
    "hand_force_view",
    "loop_timing_view",
    "lyapunov_view",
    "master_view",
    "orientation_angle_view",
    "orientation_error_view",
    "rtt_view",
    "slave_view",
    "states_view",
    "teleop_blueprint",
    "torque_view",
    "tracking_error_view",
]

_HIDDEN = rrb.EntityBehavior(visible=False)


def master_view() -> rrb.Spatial3DView:
    """The Kraft master (URDF, live joints), its tool axes and the operator's target."""
    return rrb.Spatial3DView(
        origin=paths.MASTER, name="Master site (master base frame)",
        overrides={f"{paths.MASTER}/kraft_master/collision_geometries": _HIDDEN},
    )


def slave_view() -> rrb.Spatial3DView:
    """The iiwa slave (URDF, live joints), table and wall, both tools in the common frame."""
    return rrb.Spatial3DView(
        origin=paths.SLAVE, name="Slave site (common frame)",
        overrides={f"{paths.SLAVE}/lbr_iiwa/collision_geometries": _HIDDEN},
    )


def tracking_error_view() -> rrb.TimeSeriesView:
    """|x_s − x_m| and Δx = x_s − x_m (mm, common frame) while both sides are engaged."""
    return rrb.TimeSeriesView(origin=paths.POSITION_ERROR,
                              name="Position error slave − master (mm)")


def orientation_angle_view() -> rrb.TimeSeriesView:
    """The angle between the two tool orientations, 2·asin|δε̂| (deg)."""
    return rrb.TimeSeriesView(origin=paths.ORIENTATION_ANGLE, name="Orientation error (deg)")


def orientation_error_view() -> rrb.TimeSeriesView:
    """|δε̂| and δε̂ (eq. 15), the Euler-parameter orientation error (unitless)."""
    return rrb.TimeSeriesView(origin=paths.ORIENTATION_ERROR,
                              name="δε̂, eq. 15 (unitless, |δε̂| = sin θ/2)")


def force_view() -> rrb.TimeSeriesView:
    """|F_hand| against α·s·|F_contact|: equal in steady contact (eq. 31)."""
    return rrb.TimeSeriesView(origin=paths.FORCE_NORMS,
                              name="Operator force vs scaled contact force (N)")


def hand_force_view() -> rrb.TimeSeriesView:
    """The operator's force on the master handle (N, master base frame)."""
    return rrb.TimeSeriesView(origin="/records/hand_wrench_m/force",
                              name="Hand force on the master (N, master base)")


def contact_force_view() -> rrb.TimeSeriesView:
    """The F/T sensor's contact force at the slave tool (N, slave base frame)."""
    return rrb.TimeSeriesView(origin="/records/wrench_s/force",
                              name="Contact force on the slave (N, slave base)")


def torque_view(side: str) -> rrb.TimeSeriesView:
    """Commanded joint torques (N·m) of ``side`` ("master" or "slave")."""
    suffix = {"master": "m", "slave": "s"}[side]
    return rrb.TimeSeriesView(origin=f"/records/tau_{suffix}",
                              name=f"Joint torques, {side} (N·m)")


def lyapunov_view() -> rrb.TimeSeriesView:
    """L (eq. 46) where it was computed."""
    return rrb.TimeSeriesView(origin=paths.LYAPUNOV, name="Lyapunov function L, eq. 46 (J)")


def loop_timing_view() -> rrb.TimeSeriesView:
    """Loop period and compute time of every loop (µs)."""
    return rrb.TimeSeriesView(origin=paths.LOOPS, name="Loop period and compute time (µs)")


def rtt_view() -> rrb.TimeSeriesView:
    """Age of the peer sample each controller used (ticks): the round-trip measure of the
    pose echo (``age_m``, ``age_s``)."""
    return rrb.TimeSeriesView(
        origin="/records", contents=["/records/age_m", "/records/age_s"],
        name="Age of the peer's pose used (ticks)",
    )


def gains_view() -> rrb.TimeSeriesView:
    """Gain scale of each side (0 = disengaged, 1 = full coupling)."""
    return rrb.TimeSeriesView(
        origin="/records", contents=["/records/gain_m", "/records/gain_s"],
        name="Gain scale (0 … 1)",
    )


def states_view() -> rrb.StateTimelineView:
    """Safety state of each side and the operator script's phase, as lanes."""
    return rrb.StateTimelineView(origin="/states", name="Safety states and operator phase")


def event_log_view() -> rrb.TextLogView:
    """State transitions, rejected messages, recorder gaps."""
    return rrb.TextLogView(origin=paths.EVENTS, name="Events")


def teleop_blueprint() -> rrb.Blueprint:
    """The whole dashboard (see the module docstring)."""
    more = rrb.Tabs(orientation_angle_view(), hand_force_view(), contact_force_view(),
                    gains_view(), lyapunov_view(), rtt_view(), event_log_view(), name="More")
    plots = rrb.Grid(
        tracking_error_view(), orientation_error_view(), force_view(), states_view(),
        torque_view("master"), torque_view("slave"), loop_timing_view(), more,
        grid_columns=4, name="Tracking, δε̂, forces, torques, loop timing",
    )
    return rrb.Blueprint(
        rrb.Vertical(rrb.Horizontal(master_view(), slave_view()), plots, row_shares=[3, 2]),
        rrb.TimePanel(timeline=paths.TIMELINE_SIM),
        collapse_panels=True,
    )
