"""The linearised slave (eq. 34) and its mean eigenvalue σ (eq. 35)."""

from __future__ import annotations

import numpy as np

from teleop_core._types import FloatArray
from teleop_core._validate import as_array
from teleop_core.stability._common import _gain, _positive

__all__ = ["linearised_slave", "mean_eigenvalue"]


def linearised_slave(M_s: FloatArray, J_s: FloatArray, K_ps: FloatArray, K_vs: FloatArray,
                     k_damp: float) -> np.ndarray:
    """The 2n×2n first-order form of eq. (34), state ``[δq_s; δq̇_s]``:

    ``[[0, I], [−M⁻¹ Jᵀ K_ps J, −M⁻¹ (Jᵀ K_vs J + k_damp I)]]``
    """
    M, J, Kp, D = _slave_terms(M_s, J_s, K_vs, k_damp, K_ps)
    n = M.shape[0]
    top = np.hstack([np.zeros((n, n)), np.eye(n)])
    bottom = np.hstack([-np.linalg.solve(M, J.T @ Kp @ J), -np.linalg.solve(M, D)])
    return np.vstack([top, bottom])


def mean_eigenvalue(M_s: FloatArray, J_s: FloatArray, K_vs: FloatArray, k_damp: float) -> float:
    """σ of eq. (35): ``−trace(M_s⁻¹ J_sᵀ K_vs J_s + k_damp M_s⁻¹) / (2n)``.

    The mean of the 2n eigenvalues of :func:`linearised_slave` (the trace of that matrix over
    2n), whatever K_ps: the average damping of the slave [Asada,87].
    """
    M, _, _, D = _slave_terms(M_s, J_s, K_vs, k_damp, None)
    return -float(np.trace(np.linalg.solve(M, D))) / (2 * M.shape[0])


def _slave_terms(M_s: FloatArray, J_s: FloatArray, K_vs: FloatArray, k_damp: float,
                 K_ps: FloatArray | None,
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray]:
    J = np.asarray(J_s, dtype=np.float64)
    if J.ndim != 2:
        raise ValueError(f"J_s: expected a 2-D (k, n) array, got shape {J.shape}")
    J = as_array("J_s", J, J.shape)
    k, n = J.shape
    M = as_array("M_s", M_s, (n, n))
    D = J.T @ _gain("K_vs", K_vs, k) @ J + _positive("k_damp", k_damp, False) * np.eye(n)
    Kp = None if K_ps is None else _gain("K_ps", K_ps, k)
    return M, J, Kp, D
