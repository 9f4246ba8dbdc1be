"""A URDF of the Kraft master generated from the paper's DH table (Fig. 2, see ERRATA.md).

The kinematics come from the DH rows :data:`teleop_core.kinematics.KRAFT_DH` only, through
this module's own conversion (deliberately independent of ``teleop_core.kinematics.chain``, so
that ``tests/sim/test_kinematics_pybullet.py`` is a real cross-check). For Craig's modified DH
the joint ``i`` origin, from frame ``i−1`` to frame ``i`` at ``q_i = 0``, is

    ``T = RotX(α_{i−1}) · TransX(a_{i−1}) · TransZ(d_i) · RotZ(offset_i)``

written as URDF ``xyz`` + fixed-axis ``rpy`` (``R = Rz(yaw) Ry(pitch) Rx(roll)``), with the
joint axis ``z``. Links ``kraft_link_1..6`` have the DH frames 1..6 as URDF frames; the fixed
link ``kraft_tool`` is DH frame 6 (the tool frame of ``kraft_master()``); ``kraft_base`` is
DH frame 0. Joint limits and efforts are those of ``kraft_master().joints``; the wrist roll
(joint 6) has effort 0 and no transmission: it is not actuated.

Mass properties are this project's choice for a light desktop master (the paper gives
none): each link is a cylinder (or a grip bar / knuckle) along its DH segment, 0.15-0.8 kg,
inertia tensors computed from that geometry and written in principal axes (pybullet then
uses them as is, loaded with ``URDF_USE_INERTIA_FROM_FILE``). The handle (link 6) is a grip
bar across the roll axis, which gives the roll joint a plausible inertia (3e-4 kg·m²).
"""

from __future__ import annotations

import math

import numpy as np

from sim_hw._cache import cached_text_file
from sim_hw.urdf_util import (
    box_inertia,
    cylinder_segment_inertia,
    fmt,
    inertial_xml,
    rpy_from_matrix,
    segment_origin,
    sphere_inertia,
)
from teleop_core.kinematics import KRAFT_DH, kraft_master

__all__ = ["KRAFT_LINK_MASSES_KG", "KRAFT_TOOL_LINK", "dh_origin", "kraft_urdf", "kraft_urdf_path"]

#: Link masses (kg): turret, upper arm, forearm, wrist knuckle, wrist yoke, handle.
KRAFT_LINK_MASSES_KG = (0.8, 0.5, 0.4, 0.15, 0.15, 0.25)
KRAFT_TOOL_LINK = "kraft_tool"
_RADIUS_M = (0.03, 0.02, 0.018, 0.025, 0.012, 0.015)
_GRIP_SIZE_M = (0.12, 0.03, 0.03)  # handle bar along x6, centred on the tool point


def dh_origin(alpha_prev_rad: float, a_prev_m: float, d_m: float, offset_rad: float):
    """URDF ``(xyz, rpy)`` of ``RotX(α) TransX(a) TransZ(d) RotZ(offset)`` (modified DH)."""
    ca, sa = math.cos(alpha_prev_rad), math.sin(alpha_prev_rad)
    co, so = math.cos(offset_rad), math.sin(offset_rad)
    rot_x = np.array([[1.0, 0.0, 0.0], [0.0, ca, -sa], [0.0, sa, ca]])
    rot_z = np.array([[co, -so, 0.0], [so, co, 0.0], [0.0, 0.0, 1.0]])
    xyz = np.array([a_prev_m, 0.0, 0.0]) + rot_x @ np.array([0.0, 0.0, d_m])
    return xyz, rpy_from_matrix(rot_x @ rot_z)


def _next_origin_in_link(i: int) -> np.ndarray | None:
    """Origin of DH frame i+2 in frame i+1 (zero-based i), at the next joint's zero angle."""
    if i + 1 >= len(KRAFT_DH):
        return None
    row = KRAFT_DH[i + 1]
    xyz, _ = dh_origin(math.radians(row.alpha_prev_deg), row.a_prev_m, row.d_m, 0.0)
    return xyz


def _link_shapes(i: int) -> tuple[list[tuple[np.ndarray, np.ndarray]], str | None]:
    """Segments (p0, p1) of link i (zero-based) in its frame, or a special shape name."""
    nxt = _next_origin_in_link(i)
    if nxt is None:
        return [], "grip"
    if float(np.linalg.norm(nxt)) < 1e-9:
        return [], "knuckle"
    a = KRAFT_DH[i + 1].a_prev_m
    corner = np.array([a, 0.0, 0.0])
    segs = []
    if a > 0.0:
        segs.append((np.zeros(3), corner))
    if float(np.linalg.norm(nxt - corner)) > 1e-9:
        segs.append((corner, nxt))
    return segs, None


def _geometry_xml(i: int) -> tuple[str, str]:
    """(inertial xml, visual+collision xml) of link i (zero-based)."""
    mass, r = KRAFT_LINK_MASSES_KG[i], _RADIUS_M[i]
    segs, special = _link_shapes(i)
    shapes = []
    if special == "grip":
        com, inertia = np.zeros(3), box_inertia(mass, _GRIP_SIZE_M)
        shapes.append(("0 0 0", "0 0 0", f'<box size="{" ".join(map(fmt, _GRIP_SIZE_M))}"/>'))
    elif special == "knuckle":
        com, inertia = np.zeros(3), sphere_inertia(mass, r)
        shapes.append(("0 0 0", "0 0 0", f'<sphere radius="{fmt(r)}"/>'))
    else:
        lengths = [float(np.linalg.norm(p1 - p0)) for p0, p1 in segs]
        masses = [mass * length / sum(lengths) for length in lengths]
        com, inertia = cylinder_segment_inertia(masses, segs, r)
        for (p0, p1), length in zip(segs, lengths, strict=True):
            xyz, rpy = segment_origin(p0, p1)
            geom = f'<cylinder radius="{fmt(r)}" length="{fmt(length)}"/>'
            shapes.append((" ".join(map(fmt, xyz)), " ".join(map(fmt, rpy)), geom))
    body = "".join(
        f'    <{tag}>\n      <origin xyz="{xyz}" rpy="{rpy}"/>\n'
        f"      <geometry>{geom}</geometry>\n    </{tag}>\n"
        for xyz, rpy, geom in shapes
        for tag in ("visual", "collision")
    )
    return inertial_xml(mass, com, inertia), body


def kraft_urdf() -> str:
    """The Kraft master URDF as a string (deterministic: same text every call)."""
    joints = kraft_master().joints
    parts = [
        '<?xml version="1.0"?>\n<robot name="kraft_master">\n',
        f'  <link name="kraft_base">\n{inertial_xml(1.0, np.zeros(3), np.eye(3) * 1e-3)}'
        '    <visual>\n      <origin xyz="0 0 -0.03" rpy="0 0 0"/>\n'
        '      <geometry><cylinder radius="0.06" length="0.06"/></geometry>\n'
        "    </visual>\n  </link>\n",
    ]
    parent = "kraft_base"
    for i, (row, joint) in enumerate(zip(KRAFT_DH, joints, strict=True)):
        xyz, rpy = dh_origin(
            math.radians(row.alpha_prev_deg), row.a_prev_m, row.d_m, math.radians(row.offset_deg)
        )
        child = f"kraft_link_{i + 1}"
        effort = joint.effort_limit_nm if joint.actuated else 0.0
        note = "" if joint.actuated else "    <!-- not actuated: no motor -->\n"
        parts.append(
            f'  <joint name="kraft_joint_{i + 1}" type="revolute">\n{note}'
            f'    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
            f'    <origin xyz="{" ".join(map(fmt, xyz))}" rpy="{" ".join(map(fmt, rpy))}"/>\n'
            f'    <axis xyz="0 0 1"/>\n'
            f'    <limit lower="{fmt(joint.lower_rad)}" upper="{fmt(joint.upper_rad)}" '
            f'effort="{fmt(effort)}" velocity="{fmt(joint.velocity_limit_rad_per_s)}"/>\n'
            f'    <dynamics damping="0" friction="0"/>\n  </joint>\n'
        )
        inertial, shapes = _geometry_xml(i)
        parts.append(f'  <link name="{child}">\n{inertial}{shapes}  </link>\n')
        parent = child
    parts.append(
        f'  <joint name="kraft_tool_joint" type="fixed">\n    <parent link="{parent}"/>\n'
        f'    <child link="{KRAFT_TOOL_LINK}"/>\n    <origin xyz="0 0 0" rpy="0 0 0"/>\n'
        f"  </joint>\n  <link name=\"{KRAFT_TOOL_LINK}\">\n"
        f"{inertial_xml(1e-4, np.zeros(3), np.eye(3) * 1e-9)}  </link>\n"
    )
    for i, joint in enumerate(joints):
        if joint.actuated:
            parts.append(
                f'  <transmission name="kraft_transmission_{i + 1}">\n'
                "    <type>transmission_interface/SimpleTransmission</type>\n"
                f'    <joint name="kraft_joint_{i + 1}"/>\n  </transmission>\n'
            )
    parts.append("</robot>\n")
    return "".join(parts)


def kraft_urdf_path() -> str:
    """Write :func:`kraft_urdf` to the model cache (see :mod:`sim_hw._cache`); its path."""
    return cached_text_file("kraft_master", kraft_urdf())
