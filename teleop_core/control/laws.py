"""The two stiffness control laws with Euler parameters, eqs. (36a), (36b), (40), (41b), (28).

With ``e = [Δx; δε̂]``, ``Δx = x_s − x_m`` and ``ė = [Δẋ; W(ω_s − ω_m)]`` (eq. 45):

    τ_m = + J_mᵀ (K_pm e + K_vm ė) + τ_m,grav                   (36a, errata)
    τ_s = − J_sᵀ (K_ps e + K_vs ė) + τ_s,grav + τ_red           (36b, errata)
    J = diag(I3, W) J_f                                          (40), (41b)
    τ_red = J_redᵀ K_pselb (x_elb,des − x_elb) − k_damp q̇_s      (28)

``J_f`` is the geometric Jacobian ``[v; ω]`` (eq. 37) of the tool in the common frame.
The coupling is the gradient of the potential ``½ eᵀ K_p e``, which is why the master's sign
is + and the slave's is −: ``∂e/∂q_m = −J_m`` and ``∂e/∂q_s = +J_s``.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "cartesian_wrench",
    "euler_param_jacobian",
    "master_torque",
    "redundancy_torque",
    "slave_torque",
]


def euler_param_jacobian(J_f: np.ndarray, W: np.ndarray) -> np.ndarray:
    """``diag(I3, W) J_f`` (eqs. 40, 41b): maps q̇ to ``[ẋ; d(δε̂)/dt]`` contributions."""
    J = J_f.copy()
    J[3:] = W @ J_f[3:]
    return J


def cartesian_wrench(kp: np.ndarray, kv: np.ndarray, e: np.ndarray, e_dot: np.ndarray):
    """``K_p e + K_v ė`` with diagonal gains given as 6-vectors (eqs. 18-19, 29-30)."""
    return kp * e + kv * e_dot


def master_torque(J_mf, W, kp, kv, e, e_dot, tau_grav=None) -> np.ndarray:
    """τ_m of eq. (36a): ``J_mᵀ (K_pm e + K_vm ė) + τ_m,grav``."""
    tau = euler_param_jacobian(J_mf, W).T @ cartesian_wrench(kp, kv, e, e_dot)
    return tau if tau_grav is None else tau + tau_grav


def slave_torque(J_sf, W, kp, kv, e, e_dot, tau_grav=None, tau_red=None) -> np.ndarray:
    """τ_s of eq. (36b): ``−J_sᵀ (K_ps e + K_vs ė) + τ_s,grav + τ_red``."""
    tau = -(euler_param_jacobian(J_sf, W).T @ cartesian_wrench(kp, kv, e, e_dot))
    if tau_grav is not None:
        tau = tau + tau_grav
    if tau_red is not None:
        tau = tau + tau_red
    return tau


def redundancy_torque(J_elb, k_elb, x_elb_des, x_elb, k_damp: float, qd) -> np.ndarray:
    """τ_red of eq. (28): ``J_redᵀ K_pselb (x_elb,des − x_elb) − k_damp q̇_s``.

    ``J_elb`` is the 3×n positional Jacobian of the elbow point (``J_red q̇ = Ĩ ẋ_elb``);
    ``k_elb`` the diagonal of the positive semi-definite K_pselb.
    """
    return J_elb.T @ (k_elb * (x_elb_des - x_elb)) - k_damp * qd
