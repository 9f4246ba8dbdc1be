"""The simulated master site's extra joint torque of one physics step, compiled: the drive
deadband and joint friction of the Kraft (Fig. 3) and the operator's hand (eq. 48).

The twin of :meth:`sim_hw.master_site.KraftMasterSim._substep_torque`'s numpy form (kept in
``sim_hw`` as ``_substep_torque_numpy``): ``τ = −b q̇ + Deadband(τ_cmd) − τ_cmd +
J_mᵀ (w_ext + g w_hand)``, with ``w_hand = [K (x_des − x) − D v; K_r 2 R δε̂ − D_r ω]``.
The tool pose and Jacobian come from the double-precision model of the same DH table
(teleop_core's ``kraft_master``), which pybullet's float32 link state matches to ~1e-7
(tests/sim/test_kinematics_pybullet.py).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from teleop_kernels.kinematics import JIT, fk_jacobian, from_matrix

__all__ = ["hand_substep"]


@njit(**JIT)
def _orientation_error_base(e, e_des, out):
    """``sim_hw.operator._orientation_error_base``: the vector part of ``ε_des ⊗ ε⁻¹``
    (``R δε̂`` of eq. 15 in the base frame), on the short rotation."""
    a1, a2, a3, a4 = e_des[0], e_des[1], e_des[2], e_des[3]
    b1, b2, b3, b4 = e[0], e[1], e[2], e[3]
    s = -1.0 if a4 * b4 + a1 * b1 + a2 * b2 + a3 * b3 < 0.0 else 1.0
    out[0] = s * (b4 * a1 - a4 * b1 - (a2 * b3 - a3 * b2))
    out[1] = s * (b4 * a2 - a4 * b2 - (a3 * b1 - a1 * b3))
    out[2] = s * (b4 * a3 - a4 * b3 - (a1 * b2 - a2 * b1))


@njit(**JIT)
def hand_substep(q, qd, tau_cmd, fixed, offsets, T_flange_tool, static, kinetic, stick_v,
                 viscous, deadband, grip, target_pos, target_eps, external, gains):
    """Returns ``[τ (n), motor forces (n), hand wrench (6)]``; ``gains`` = (K, D, K_r, D_r)
    of the hand (N/m, N·s/m, N·m/rad, N·m·s/rad)."""
    n = q.shape[0]
    out = np.zeros(2 * n + 6)
    for i in range(n):
        out[n + i] = static[i] if abs(qd[i]) < stick_v else kinetic[i]
        t = tau_cmd[i]
        sign = 1.0 if t > 0.0 else (-1.0 if t < 0.0 else 0.0)
        out[i] = (-viscous * qd[i] + sign * max(abs(t) - deadband[i], 0.0)) - t
    has_external = False
    for r in range(6):
        if external[r] != 0.0:
            has_external = True
    if grip == 0.0 and not has_external:
        return out
    frames = np.empty((n, 4, 4))
    T_tool = np.empty((4, 4))
    J = np.empty((6, n))
    fk_jacobian(q, fixed, offsets, T_flange_tool, frames, T_tool, J)
    wrench = external.copy()
    if grip > 0.0:
        twist = np.zeros(6)
        for r in range(6):
            for i in range(n):
                twist[r] += J[r, i] * qd[i]
        eps = np.empty(4)
        from_matrix(T_tool[:3, :3], eps)
        e_o = np.empty(3)
        _orientation_error_base(eps, target_eps, e_o)
        k, d, kr, dr = gains[0], gains[1], gains[2], gains[3]
        for r in range(3):
            h = grip * (k * (target_pos[r] - T_tool[r, 3]) - d * twist[r])
            hr = grip * (kr * 2.0 * e_o[r] - dr * twist[3 + r])
            out[2 * n + r] = h
            out[2 * n + 3 + r] = hr
            wrench[r] += h
            wrench[3 + r] += hr
    for i in range(n):
        acc = 0.0
        for r in range(6):
            acc += J[r, i] * wrench[r]
        out[i] = out[i] + acc
    return out


def warm_up(n: int = 6) -> None:
    """Compile :func:`hand_substep` (or load it from numba's cache) for an ``n``-joint arm,
    with the argument types the master site passes."""
    z, v = np.zeros(n), np.zeros
    hand_substep(z, z.copy(), z.copy(), np.tile(np.eye(4), (n, 1, 1)), z.copy(), np.eye(4),
                 z.copy(), z.copy(), 0.01, 0.0, z.copy(), 0.0, v(3), np.array([0.0, 0.0, 0.0, 1.0]),
                 v(6), v(4))
