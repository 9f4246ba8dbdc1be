"""The coupling error a contact holds in equilibrium: what the slave's error is, at steady
state, when the environment pushes back on its tool (eq. 31).

The slave's law (eq. 36b, errata) is τ_s = −J_sᵀ (K_ps e + K_vs ė) + τ_s,grav + τ_red with
J_s = diag(I, W) J_sf (eqs. 40-41b, W of eq. 44), e = [Δx; δε̂], Δx = x_s − x_m. At rest its
coupling exerts the wrench −diag(I, Wᵀ) K_ps e on the tool; the environment's wrench
[F; M] (base frame, moments about the tool point: the wrist F/T sensor's convention)
balances it when

    K_p Δx = F,      Wᵀ K_o δε̂ = M          (eq. 31, without the redundancy term),

so e_eq = [K_p⁻¹ F; (Wᵀ K_o)⁻¹ M]. In free space e_eq ≈ 0; pushing 16 N on the wall with
K_p = 2000 N/m it is the 8 mm the slave lags behind the master's mapped pose. The safety
machine lets a slave re-engage within tolerance of it (a master that kept its mapping
brings the same push back), and within tolerance of zero (a master that re-indexed).
"""

from __future__ import annotations

import numpy as np

__all__ = ["equilibrium_error"]


def equilibrium_error(wrench: np.ndarray, W: np.ndarray, kp: np.ndarray) -> np.ndarray:
    """``e_eq`` (6,) for the environment's ``wrench`` [F (N); M (N·m)] on the tool, W (3×3,
    eq. 44) of the same tick and the diagonal stiffness ``kp`` [K_p (N/m); K_o (N·m)].
    Without a usable W (singular at δε4 = 0, a half-turn error; or not finite, the Euler-angle
    coupling kept for comparison) the orientation part is zero: the free-space criterion."""
    wrench = np.asarray(wrench, dtype=float)
    W = np.asarray(W, dtype=float)
    out = np.zeros(6)
    out[:3] = wrench[:3] / kp[:3]
    if np.all(np.isfinite(W)):
        try:
            out[3:] = np.linalg.solve(W.T * kp[3:], wrench[3:])
        except np.linalg.LinAlgError:
            pass
    return out
