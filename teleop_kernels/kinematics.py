"""Compiled kinematics of one tick: FK and the geometric Jacobian, the mapping, Euler
parameters of a rotation, and the coupling error with W.

Each function is the compiled twin of a teleop_core function (named in its docstring), with
the same formula and the same conventions: scalar-last Euler parameters
``[ε1, ε2, ε3, ε4]``, frames in names, ``[v; ω]`` twists. Products are evaluated in a fixed
order (sequential chain products instead of teleop_core's batched scan), so results agree
with the numpy reference to round-off, not bit for bit (tests/core/test_kernels.py: 1e-12).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["coupling_error", "fk_jacobian", "from_matrix", "map_state", "relative_and_w"]

JIT = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}


@njit(**JIT)
def fk_jacobian(q, fixed, offsets, T_flange_tool, frames, T_base_tool, J_base):
    """:meth:`teleop_core.kinematics.chain.ChainModel.compute_unchecked` (eq. 37).

    ``frames[i] = T_base_joint[i] = L_0 ⋯ L_i`` with ``L_i = T_parent_joint[i] RotZ(q_i +
    offset_i)``; ``J_base[:, i] = [z_i × (p_tool − p_i); z_i]``. Writes the three outputs.
    """
    n = q.shape[0]
    prev = np.eye(4)
    for i in range(n):
        th = q[i] + offsets[i]
        c, s = math.cos(th), math.sin(th)
        F = fixed[i]
        L = F.copy()
        for r in range(3):
            L[r, 0] = F[r, 0] * c + F[r, 1] * s
            L[r, 1] = F[r, 1] * c - F[r, 0] * s
        for r in range(3):
            for k in range(4):
                acc = prev[r, 0] * L[0, k] + prev[r, 1] * L[1, k] + prev[r, 2] * L[2, k]
                if k == 3:
                    acc += prev[r, 3]
                frames[i, r, k] = acc
        frames[i, 3, 0] = frames[i, 3, 1] = frames[i, 3, 2] = 0.0
        frames[i, 3, 3] = 1.0
        prev = frames[i]
    last = frames[n - 1]
    for r in range(4):
        for k in range(4):
            acc = 0.0
            for m in range(4):
                acc += last[r, m] * T_flange_tool[m, k]
            T_base_tool[r, k] = acc
    px, py, pz = T_base_tool[0, 3], T_base_tool[1, 3], T_base_tool[2, 3]
    for i in range(n):
        zx, zy, zz = frames[i, 0, 2], frames[i, 1, 2], frames[i, 2, 2]
        dx, dy, dz = px - frames[i, 0, 3], py - frames[i, 1, 3], pz - frames[i, 2, 3]
        J_base[0, i] = zy * dz - zz * dy
        J_base[1, i] = zz * dx - zx * dz
        J_base[2, i] = zx * dy - zy * dx
        J_base[3, i] = zx
        J_base[4, i] = zy
        J_base[5, i] = zz


@njit(**JIT)
def from_matrix(m, out):
    """:func:`teleop_core.euler_params.from_matrix_unchecked`: Euler parameters of a rotation
    (Shepperd's largest-pivot branch), ε4 ≥ 0, unit norm; written into ``out`` (4,)."""
    m00, m01, m02 = m[0, 0], m[0, 1], m[0, 2]
    m10, m11, m12 = m[1, 0], m[1, 1], m[1, 2]
    m20, m21, m22 = m[2, 0], m[2, 1], m[2, 2]
    tr = m00 + m11 + m22
    if tr >= m00 and tr >= m11 and tr >= m22:
        w = 0.5 * math.sqrt(max(1.0 + tr, 0.0))
        f = 0.25 / w
        x, y, z = (m21 - m12) * f, (m02 - m20) * f, (m10 - m01) * f
    elif m00 >= m11 and m00 >= m22:
        x = 0.5 * math.sqrt(max(1.0 + m00 - m11 - m22, 0.0))
        f = 0.25 / x
        y, z, w = (m10 + m01) * f, (m20 + m02) * f, (m21 - m12) * f
    elif m11 >= m22:
        y = 0.5 * math.sqrt(max(1.0 + m11 - m22 - m00, 0.0))
        f = 0.25 / y
        z, x, w = (m21 + m12) * f, (m01 + m10) * f, (m02 - m20) * f
    else:
        z = 0.5 * math.sqrt(max(1.0 + m22 - m00 - m11, 0.0))
        f = 0.25 / z
        x, y, w = (m02 + m20) * f, (m12 + m21) * f, (m10 - m01) * f
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if w < 0.0:
        n = -n
    out[0], out[1], out[2], out[3] = x / n, y / n, z / n, w / n


@njit(**JIT)
def _mat3(a, b):
    """``a @ b`` for 3×3 (explicit: numba's matmul would need SciPy's BLAS)."""
    out = np.empty((3, 3))
    for r in range(3):
        for k in range(3):
            out[r, k] = a[r, 0] * b[0, k] + a[r, 1] * b[1, k] + a[r, 2] * b[2, k]
    return out


@njit(**JIT)
def map_state(T_base_tool, J_base, qd, scale, R_map, unrotated, p_offset, R_align,
              J, pose):
    """:meth:`teleop_core.mapping.WorkspaceMapping.map_state`: the tool's pose and twist in
    the common frame and the mapped Jacobian ``J = diag(s R_map, R_map) J_base``.

    ``pose`` (13,) receives ``[x (3), ε (4), v (3), ω (3)]``; ``J`` (6, n) the Jacobian.
    """
    n = J_base.shape[1]
    R_tool = np.empty((3, 3))
    for r in range(3):
        for k in range(3):
            R_tool[r, k] = T_base_tool[r, k]
    if unrotated:
        for i in range(n):
            for r in range(3):
                J[r, i] = J_base[r, i] * scale
                J[r + 3, i] = J_base[r + 3, i]
        for r in range(3):
            pose[r] = scale * T_base_tool[r, 3] + p_offset[r]
        R = _mat3(R_tool, R_align)
    else:
        for i in range(n):
            for r in range(3):
                J[r, i] = scale * (R_map[r, 0] * J_base[0, i] + R_map[r, 1] * J_base[1, i]
                                   + R_map[r, 2] * J_base[2, i])
                J[r + 3, i] = (R_map[r, 0] * J_base[3, i] + R_map[r, 1] * J_base[4, i]
                               + R_map[r, 2] * J_base[5, i])
        for r in range(3):
            pose[r] = scale * (R_map[r, 0] * T_base_tool[0, 3] + R_map[r, 1] * T_base_tool[1, 3]
                               + R_map[r, 2] * T_base_tool[2, 3]) + p_offset[r]
        R = _mat3(_mat3(R_map, R_tool), R_align)
    from_matrix(R, pose[3:7])
    for r in range(6):
        acc = 0.0
        for i in range(n):
            acc += J[r, i] * qd[i]
        pose[7 + r] = acc


@njit(**JIT)
def relative_and_w(eps_m, eps_s, sign_s, d, W):
    """:func:`teleop_core.control.pose.relative_and_w` with ``ε_S`` multiplied by
    ``sign_s`` (±1): ``[δε̂, δε4]`` of eqs. (15)-(16) into ``d`` (4,) (the formula of
    :func:`teleop_core.euler_params.relative_unchecked`), W of eq. (44) into ``W`` (3, 3)."""
    x1, y1, z1, w1 = eps_m[0], eps_m[1], eps_m[2], eps_m[3]
    x2, y2, z2, w2 = sign_s * eps_s[0], sign_s * eps_s[1], sign_s * eps_s[2], sign_s * eps_s[3]
    d[0] = w1 * x2 - w2 * x1 - (y1 * z2 - z1 * y2)
    d[1] = w1 * y2 - w2 * y1 - (z1 * x2 - x1 * z2)
    d[2] = w1 * z2 - w2 * z1 - (x1 * y2 - y1 * x2)
    d[3] = w1 * w2 + x1 * x2 + y1 * y2 + z1 * z2
    W[0, 0] = 0.5 * (x2 * x1 + w2 * w1 - z2 * z1 - y2 * y1)
    W[0, 1] = 0.5 * (x2 * y1 + w2 * z1 + z2 * w1 + y2 * x1)
    W[0, 2] = 0.5 * (x2 * z1 - w2 * y1 + z2 * x1 - y2 * w1)
    W[1, 0] = 0.5 * (y2 * x1 - z2 * w1 - w2 * z1 + x2 * y1)
    W[1, 1] = 0.5 * (y2 * y1 - z2 * z1 + w2 * w1 - x2 * x1)
    W[1, 2] = 0.5 * (y2 * z1 + z2 * y1 + w2 * x1 + x2 * w1)
    W[2, 0] = 0.5 * (z2 * x1 + y2 * w1 + x2 * z1 + w2 * y1)
    W[2, 1] = 0.5 * (z2 * y1 + y2 * z1 - x2 * w1 - w2 * x1)
    W[2, 2] = 0.5 * (z2 * z1 - y2 * y1 - x2 * x1 + w2 * w1)


@njit(**JIT)
def coupling_error(master, slave, e, e_dot, W):
    """:func:`teleop_core.control.pose.coupling_error` for poses ``[x, ε, v, ω]`` (13,):
    ``e = [x_s − x_m; δε̂]``, ``ė = [v_s − v_m; W (ω_s − ω_m)]`` (eqs. 15, 45), the slave's
    ε negated when δε4 < 0 (q ≡ −q: the short rotation). Returns δε4 (≥ 0)."""
    d = np.empty(4)
    relative_and_w(master[3:7], slave[3:7], 1.0, d, W)
    if d[3] < 0.0:
        relative_and_w(master[3:7], slave[3:7], -1.0, d, W)
    for r in range(3):
        e[r] = slave[r] - master[r]
        e[r + 3] = d[r]
        e_dot[r] = slave[7 + r] - master[7 + r]
    dw0 = slave[10] - master[10]
    dw1 = slave[11] - master[11]
    dw2 = slave[12] - master[12]
    for r in range(3):
        e_dot[r + 3] = W[r, 0] * dw0 + W[r, 1] * dw1 + W[r, 2] * dw2
    return d[3]
