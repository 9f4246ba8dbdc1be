"""Kinematic models of both arms: FK, link frames and geometric Jacobians (eq. 37).

``kraft_master()`` (the paper's DH table) and ``slave_arm()`` (the 7-DOF iiwa) return
immutable :class:`ChainModel` objects; ``model.compute(q)`` gives all per-configuration
quantities at once (:class:`ChainData`).
"""

from teleop_core.kinematics.chain import ChainData, ChainModel, Joint, elbow_jacobian
from teleop_core.kinematics.dh import DHRow, dh_fixed_transform, dh_joint
from teleop_core.kinematics.iiwa import slave_arm, urdf_origin
from teleop_core.kinematics.kraft import KRAFT_DH, kraft_jacobian_frame3, kraft_master

__all__ = [
    "KRAFT_DH",
    "ChainData",
    "ChainModel",
    "DHRow",
    "Joint",
    "dh_fixed_transform",
    "dh_joint",
    "elbow_jacobian",
    "kraft_jacobian_frame3",
    "kraft_master",
    "slave_arm",
    "urdf_origin",
]
