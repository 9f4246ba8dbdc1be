"""The 7-DOF slave: the KUKA LBR iiwa 14 of pybullet_data's ``kuka_iiwa/model.urdf``.

The joint origins and axes below are that URDF's, transcribed (teleop_core reads no files);
``tests/sim/test_kinematics_pybullet.py`` checks them against pybullet's own FK and Jacobian.
Every joint turns about its frame's z axis; URDF ``rpy`` is fixed-axis roll-pitch-yaw,
``R = Rz(yaw) Ry(pitch) Rx(roll)``. The tool frame is the frame of the last link
(``lbr_iiwa_link_7``); the elbow is the origin of joint 4's frame, for the redundancy
term of eq. (28).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from teleop_core.kinematics.chain import ChainModel, Joint

__all__ = ["IIWA_JOINT_ORIGINS", "slave_arm", "urdf_origin"]

_PI2 = 1.57079632679
_PI = 3.14159265359

#: (xyz, rpy, limit rad) of lbr_iiwa_joint_1..7 in model.urdf.
_Vec3 = tuple[float, float, float]
IIWA_JOINT_ORIGINS: tuple[tuple[_Vec3, _Vec3, float], ...] = (
    ((0.0, 0.0, 0.1575), (0.0, 0.0, 0.0), 2.96705972839),
    ((0.0, 0.0, 0.2025), (_PI2, 0.0, _PI), 2.09439510239),
    ((0.0, 0.2045, 0.0), (_PI2, 0.0, _PI), 2.96705972839),
    ((0.0, 0.0, 0.2155), (_PI2, 0.0, 0.0), 2.09439510239),
    ((0.0, 0.1845, 0.0), (-_PI2, _PI, 0.0), 2.96705972839),
    ((0.0, 0.0, 0.2155), (_PI2, 0.0, 0.0), 2.09439510239),
    ((0.0, 0.081, 0.0), (-_PI2, _PI, 0.0), 3.05432619099),
)

#: Torque limits used by the controller (N·m): the LBR iiwa 14 datasheet's, derated.
IIWA_EFFORT_LIMITS_NM = (150.0, 150.0, 100.0, 100.0, 80.0, 30.0, 30.0)
IIWA_ELBOW_JOINT = 3  # zero-based index of lbr_iiwa_joint_4


def urdf_origin(xyz: Sequence[float], rpy: Sequence[float]) -> np.ndarray:
    """4×4 transform of a URDF ``<origin xyz rpy>`` (``R = Rz(y) Ry(p) Rx(r)``)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = (math.cos(r), math.sin(r), math.cos(p), math.sin(p),
                              math.cos(y), math.sin(y))
    T = np.eye(4)
    T[:3, :3] = [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
    T[:3, 3] = xyz
    return T


def slave_arm() -> ChainModel:
    """The iiwa as a :class:`ChainModel`: tool = link 7 frame, elbow = joint 4 origin."""
    joints = tuple(
        Joint(
            f"lbr_iiwa_joint_{i + 1}",
            urdf_origin(xyz, rpy),
            lower_rad=-lim,
            upper_rad=lim,
            effort_limit_nm=tau,
            velocity_limit_rad_per_s=1.5,
        )
        for i, ((xyz, rpy, lim), tau) in enumerate(
            zip(IIWA_JOINT_ORIGINS, IIWA_EFFORT_LIMITS_NM, strict=True)
        )
    )
    return ChainModel("kuka_iiwa", joints, elbow_joint=IIWA_ELBOW_JOINT)
