"""Columns of one batch of ticks: what :class:`~dashboards.recorder.sink.RerunSink` sends with
``send_columns`` (one call per entity, all rows of the batch at once).

Pure functions of numpy arrays that return ``(entity path, component columns)`` pairs; the
time columns are built once per batch by :func:`time_columns`.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping

import numpy as np
import rerun as rr

from dashboards.recorder import paths
from teleop_core.metrics import engaged_mask, orientation_errors
from teleop_core.safety.states import SafetyState

__all__ = [
    "derived_columns",
    "joint_columns",
    "pose_columns",
    "record_columns",
    "state_change_columns",
    "time_columns",
]

Columns = list[tuple[str, list]]
DerivedColumns = list[tuple[str, list, np.ndarray]]


def time_columns(ticks: np.ndarray, period_s: float, wall_ns: np.ndarray) -> list:
    """``tick`` (sequence), ``sim_time`` (duration, tick × period) and ``wall_time``."""
    return [
        rr.TimeColumn(paths.TIMELINE_TICK, sequence=ticks),
        rr.TimeColumn(paths.TIMELINE_SIM, duration=ticks * period_s),
        rr.TimeColumn(paths.TIMELINE_WALL, timestamp=wall_ns.astype("datetime64[ns]")),
    ]


def record_columns(arrays: Mapping[str, np.ndarray], phase: np.ndarray) -> Columns:
    """Every record field except ``tick`` (the timeline) as float64 Scalars, plus the phase."""
    out: Columns = []
    for name, arr in arrays.items():
        if name == "tick":
            continue
        data = np.asarray(arr, dtype=np.float64)
        for path, start, stop in paths.field_entity(name):
            part = data if data.ndim == 1 else data[:, start:stop]
            out.append((path, rr.Scalars.columns(scalars=np.ascontiguousarray(part))))
    out.append((paths.PHASE, rr.AnyValues.columns(phase=[str(p) for p in phase])))
    return out


def _unit_or_identity(eps: np.ndarray) -> np.ndarray:
    """Rows of Euler parameters for display; all-zero rows (no pose yet) become identity."""
    norm = np.linalg.norm(eps, axis=1)
    out = eps.copy()
    out[norm < 1e-9] = (0.0, 0.0, 0.0, 1.0)
    return out


def pose_columns(arrays: Mapping[str, np.ndarray]) -> Columns:
    """Tool poses in the common frame (slave space) and the operator target (master space)."""
    out: Columns = []
    for path, x, eps in (
        (paths.TOOL_SLAVE, "x_s", "eps_s"),
        (paths.TOOL_MASTER, "x_m", "eps_m"),
    ):
        if x in arrays and eps in arrays:
            out.append((path, rr.Transform3D.columns(
                translation=arrays[x], quaternion=_unit_or_identity(arrays[eps]))))
    if "target_m" in arrays:
        out.append((paths.OPERATOR_TARGET,
                    rr.Transform3D.columns(translation=arrays["target_m"])))
    return out


def joint_quaternions(joint, q: np.ndarray) -> np.ndarray:
    """(n, 4) xyzw rotations of a revolute joint at angles ``q``: the URDF origin rotation
    followed by the rotation about the joint axis (vectorised ``compute_transform``)."""
    half = 0.5 * np.asarray(q, dtype=np.float64)
    bv = np.sin(half)[:, None] * joint.axis
    bw = np.cos(half)[:, None]
    av, aw = joint.quat_origin_xyzw[:3], joint.quat_origin_xyzw[3]
    v = aw * bv + bw * av + np.cross(av, bv)
    w = aw * bw - (bv @ av)[:, None]
    return np.hstack([v, w])


def joint_columns(side: str, joints, q: np.ndarray) -> Columns:
    """Animated URDF joint transforms (named frames) of one arm: ``joints[i]`` ↔ ``q[:, i]``
    (``joints`` are :class:`dashboards.recorder.scene.JointSpec`)."""
    n = q.shape[0]
    return [
        (paths.joint_path(side, joint.name), rr.Transform3D.columns(
            translation=np.broadcast_to(joint.translation, (n, 3)),
            quaternion=joint_quaternions(joint, q[:, i]),
            parent_frame=[joint.parent_frame] * n, child_frame=[joint.child_frame] * n))
        for i, joint in enumerate(joints)
    ]


def _engaged_rows(arrays: Mapping[str, np.ndarray], n: int) -> np.ndarray:
    """Rows where both sides are engaged at full gain (all rows if the batch lacks states)."""
    if all(k in arrays for k in ("state_m", "state_s", "gain_m", "gain_s")):
        return np.nonzero(engaged_mask(arrays))[0]
    return np.arange(n)


def derived_columns(arrays: Mapping[str, np.ndarray], force_scale: float) -> DerivedColumns:
    """Plots derived from the records, as ``(path, columns, rows)`` (``rows`` indexes the
    batch; a plot with no rows is left out). On engaged ticks only (before indexing the error is
    meaningless and would swamp the scale): the position error [|x_s − x_m|, Δx, Δy, Δz]
    (mm), the orientation error [|δε̂|, δε̂1..3] (eq. 15, δε̂ from ``e_s``) and its angle
    2·asin|δε̂| (deg). On every tick: ``|F_hand|`` against ``α s |F_contact|`` (N; eq. 31
    predicts them equal in steady contact)."""
    out: DerivedColumns = []
    n = next(iter(arrays.values())).shape[0] if arrays else 0
    rows = _engaged_rows(arrays, n)
    if rows.size and "x_s" in arrays and "x_m" in arrays:
        dx = (arrays["x_s"][rows] - arrays["x_m"][rows]) * 1000.0
        err = np.column_stack([np.linalg.norm(dx, axis=1), dx])
        out.append((paths.POSITION_ERROR, rr.Scalars.columns(scalars=err), rows))
    if rows.size and "eps_s" in arrays and "eps_m" in arrays:
        norm = orientation_errors(arrays["eps_m"][rows], arrays["eps_s"][rows])
        angle = np.degrees(2.0 * np.arcsin(np.clip(norm, 0.0, 1.0)))
        if "e_s" in arrays:  # δε̂ as the slave computed it (e_s[3:], eq. 15)
            values = np.column_stack([norm, arrays["e_s"][rows, 3:6]])
        else:
            values = norm
        out.append((paths.ORIENTATION_ERROR, rr.Scalars.columns(scalars=values), rows))
        out.append((paths.ORIENTATION_ANGLE, rr.Scalars.columns(scalars=angle), rows))
    if n and "hand_wrench_m" in arrays and "wrench_s" in arrays:
        forces = np.column_stack([
            np.linalg.norm(arrays["hand_wrench_m"][:, :3], axis=1),
            force_scale * np.linalg.norm(arrays["wrench_s"][:, :3], axis=1),
        ])
        out.append((paths.FORCE_NORMS, rr.Scalars.columns(scalars=forces), np.arange(n)))
    return out


def state_label(value: int) -> str:
    try:
        return SafetyState(int(value)).name
    except ValueError:
        return f"STATE_{int(value)}"


def changes(values: np.ndarray, previous) -> np.ndarray:
    """Indices of the rows whose value differs from the row before (``previous`` before 0)."""
    if values.size == 0:
        return np.zeros(0, dtype=np.int64)
    first = previous is None or values[0] != previous
    rest = np.nonzero(values[1:] != values[:-1])[0] + 1
    return np.concatenate([[0], rest]) if first else rest


def state_change_columns(
    ticks: np.ndarray, values: np.ndarray, previous, label=str
) -> Iterator[tuple[np.ndarray, list]]:
    """(change ticks, StateChange columns) of the rows where ``values`` changes, or nothing."""
    idx = changes(values, previous)
    if idx.size:
        yield ticks[idx], rr.StateChange.columns(state=[label(v) for v in values[idx]])
