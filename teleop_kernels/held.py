"""The hardware's held torque (TorqueCommand mode IMPEDANCE), compiled: the twin of
:meth:`teleop_core.control.joint_impedance.JointImpedance.torque` on the wire vector.

    τ = τ_ff − S_Kᵀ S_K (q − q_ref) − S_Dᵀ S_D (q̇ − q̇_ref)     (eq. 36b linearised)

``impedance`` is the wire form ``[q_ref, q̇_ref, S_K row-major, S_D row-major]`` (14 n
values, docs/protocol.md §4.2). At the reference state the result is ``τ_ff`` itself, bit for
bit, as the numpy form returns it; elsewhere the two agree to round-off
(tests/core/test_kernels.py).
"""

from __future__ import annotations

import numpy as np
from numba import njit, types

from teleop_kernels.kinematics import JIT

__all__ = ["held_torque", "warm_up"]


@njit(**JIT)
def _subtract_gram(out, impedance, factor, offset, x, n):
    """``out −= Sᵀ S (x − x_ref)``, S the 6 × n factor at ``impedance[factor:]``, x_ref at
    ``impedance[offset:]``."""
    for i in range(6):
        row = 0.0  # (S (x − x_ref))_i
        for j in range(n):
            row += impedance[factor + i * n + j] * (x[j] - impedance[offset + j])
        for j in range(n):
            out[j] -= impedance[factor + i * n + j] * row


#: Read-only, any layout: one compiled specialization serves writable arrays and the
#: read-only views of a decoded command or a frozen state alike (no compile mid-loop).
_VECTOR = types.Array(types.float64, 1, "A", readonly=True)


@njit(types.float64[::1](_VECTOR, _VECTOR, _VECTOR, _VECTOR), **JIT)
def held_torque(tau_ff, impedance, q, qd):
    """``τ_ff`` (n,) held with ``impedance`` (14 n,) against the state ``(q, q̇)``; a new
    array."""
    n = q.shape[0]
    out = tau_ff.copy()
    for j in range(n):
        if q[j] != impedance[j] or qd[j] != impedance[n + j]:
            _subtract_gram(out, impedance, 2 * n, 0, q, n)
            _subtract_gram(out, impedance, 8 * n, n, qd, n)
            break
    return out


def warm_up(dof: int) -> None:
    """Run once before the first tick (the kernel is compiled, or loaded from numba's
    cache, when this module is imported: its signature is explicit)."""
    z = np.zeros(dof)
    held_torque(z, np.zeros(14 * dof), z, np.ones(dof))
