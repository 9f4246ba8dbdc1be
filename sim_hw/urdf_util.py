"""Small helpers to write URDF: rpy angles, shape placement, inertia tensors.

URDF ``rpy`` is fixed-axis roll-pitch-yaw: ``R = Rz(yaw) · Ry(pitch) · Rx(roll)``. Inertias are
written in principal axes (the ``<inertial><origin rpy>`` rotates them), so that any URDF
loader, pybullet included, uses them without a diagonalisation of its own.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "box_inertia",
    "cylinder_segment_inertia",
    "fmt",
    "inertial_xml",
    "matrix_from_rpy",
    "rpy_from_matrix",
    "segment_origin",
    "sphere_inertia",
]

_GIMBAL = 1e-9
_TINY = 1e-15  # printed as 0: round-off of cos(±90°) and the like


def fmt(x: float) -> str:
    """A float printed exactly (shortest round-trip repr); round-off below 1e-15 as ``0``."""
    x = float(x)
    return "0" if abs(x) < _TINY else repr(x)


def matrix_from_rpy(rpy) -> np.ndarray:
    """``Rz(yaw) Ry(pitch) Rx(roll)`` of a URDF ``rpy`` triple."""
    r, p, y = (float(v) for v in rpy)
    cr, sr, cp, sp = math.cos(r), math.sin(r), math.cos(p), math.sin(p)
    cy, sy = math.cos(y), math.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def rpy_from_matrix(R) -> np.ndarray:
    """URDF ``rpy`` of a rotation matrix; at pitch = ±90° (gimbal lock) roll is set to 0."""
    R = np.asarray(R, dtype=np.float64)
    pitch = math.atan2(-R[2, 0], math.hypot(R[0, 0], R[1, 0]))
    if math.hypot(R[0, 0], R[1, 0]) > _GIMBAL:
        roll = math.atan2(R[2, 1], R[2, 2])
        yaw = math.atan2(R[1, 0], R[0, 0])
    else:
        roll = 0.0
        yaw = math.atan2(-R[0, 1], R[1, 1])
    return np.array([roll, pitch, yaw])


def _frame_with_z(u: np.ndarray) -> np.ndarray:
    """A rotation whose third column is the unit vector ``u``."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(u[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, u)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(u, x), u])


def segment_origin(p0, p1) -> tuple[np.ndarray, np.ndarray]:
    """``(xyz, rpy)`` placing a z-aligned cylinder between points ``p0`` and ``p1``."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    u = (p1 - p0) / np.linalg.norm(p1 - p0)
    return 0.5 * (p0 + p1), rpy_from_matrix(_frame_with_z(u))


def box_inertia(mass: float, size) -> np.ndarray:
    """Inertia tensor of a solid box about its centre (kg·m²)."""
    lx, ly, lz = size
    return mass / 12.0 * np.diag([ly**2 + lz**2, lx**2 + lz**2, lx**2 + ly**2])


def sphere_inertia(mass: float, radius: float) -> np.ndarray:
    """Inertia tensor of a solid sphere about its centre (kg·m²)."""
    return 0.4 * mass * radius**2 * np.eye(3)


def cylinder_segment_inertia(masses, segments, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Centre of mass and inertia (about it) of solid cylinders along ``segments`` (p0, p1)."""
    masses = [float(m) for m in masses]
    centres = [0.5 * (np.asarray(a, float) + np.asarray(b, float)) for a, b in segments]
    com = sum(m * c for m, c in zip(masses, centres, strict=True)) / sum(masses)
    inertia = np.zeros((3, 3))
    for m, c, (a, b) in zip(masses, centres, segments, strict=True):
        axis = np.asarray(b, float) - np.asarray(a, float)
        length = float(np.linalg.norm(axis))
        u = axis / length
        perp = m * (3.0 * radius**2 + length**2) / 12.0
        along = 0.5 * m * radius**2
        inertia += perp * (np.eye(3) - np.outer(u, u)) + along * np.outer(u, u)
        d = c - com
        inertia += m * (float(d @ d) * np.eye(3) - np.outer(d, d))
    return com, inertia


def inertial_xml(mass: float, com, inertia) -> str:
    """``<inertial>`` with the tensor ``inertia`` (about ``com``) written in principal axes."""
    moments, axes = np.linalg.eigh(0.5 * (inertia + inertia.T))
    if np.linalg.det(axes) < 0.0:
        axes[:, 0] = -axes[:, 0]
    rpy = rpy_from_matrix(axes)
    ixx, iyy, izz = (max(float(v), 1e-12) for v in moments)
    return (
        "    <inertial>\n"
        f'      <origin xyz="{" ".join(map(fmt, com))}" rpy="{" ".join(map(fmt, rpy))}"/>\n'
        f'      <mass value="{fmt(mass)}"/>\n'
        f'      <inertia ixx="{fmt(ixx)}" ixy="0" ixz="0" iyy="{fmt(iyy)}" iyz="0" '
        f'izz="{fmt(izz)}"/>\n    </inertial>\n'
    )
