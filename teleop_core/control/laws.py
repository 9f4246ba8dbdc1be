"""The two stiffness control laws with Euler parameters, eqs. (36a), (36b), (40), (41b), (28).

With ``e = [Δx; δε̂]``, ``Δx = x_s − x_m`` and ``ė = [Δẋ; W(ω_s − ω_m)]`` (eq. 45):

    w   = K_p e + K_v ė                                           (18-19, 29-30)
    τ_m = + J_mᵀ w + τ_m,grav                                     (36a, errata)
    τ_s = − J_sᵀ w + τ_s,grav + τ_red                             (36b, errata)
    J = diag(I3, W) J_f                                           (40), (41b)
    τ_red = J_redᵀ K_pselb (x_elb,des − x_elb) − k_damp q̇_s       (28)

``J_f`` is the geometric Jacobian ``[v; ω]`` (eq. 37) of the tool in the common frame.
The coupling is the gradient of the potential ``½ eᵀ K_p e``, which is why the master's sign
is + and the slave's is −: ``∂e/∂q_m = −J_m`` and ``∂e/∂q_s = +J_s``.

These functions are what a controller's tick runs (:mod:`teleop_core.control.master`,
:mod:`teleop_core.control.slave`): :func:`cartesian_wrench`, then the wrench's later steps
of :mod:`teleop_core.control.steps` (gain ramp, force feedback, wrench limit, passivity),
then :func:`master_torque` / :func:`slave_torque` on the resulting ``w``. Without those steps
(``gain_scale = 1``, all off, the limit inactive) the tick is eq. (36a/b) exactly.
"""

from __future__ import annotations

import numpy as np

from teleop_core._types import FloatArray

__all__ = [
    "cartesian_wrench",
    "euler_param_jacobian",
    "master_torque",
    "redundancy_torque",
    "slave_torque",
]


def euler_param_jacobian(J_f: FloatArray, W: FloatArray) -> FloatArray:
    """``diag(I3, W) J_f`` (eqs. 40, 41b): maps q̇ to ``[ẋ; d(δε̂)/dt]`` contributions."""
    J = J_f.copy()
    J[3:] = W @ J_f[3:]
    return J


def cartesian_wrench(kp: FloatArray, kv: FloatArray, e: FloatArray,
                     e_dot: FloatArray) -> FloatArray:
    """``w = K_p e + K_v ė`` with diagonal gains given as 6-vectors (eqs. 18-19, 29-30): the
    generalized force inside the brackets of eqs. (36a/b)."""
    return kp * e + kv * e_dot


def _transpose_map(J_f: FloatArray, G: FloatArray, w: FloatArray) -> FloatArray:
    """``J_εᵀ w = J_fᵀ [w_v; Gᵀ w_o]`` with ``J_ε = diag(I3, G) J_f`` never formed."""
    return J_f.T @ np.concatenate((w[:3], G.T @ w[3:]))


def master_torque(J_mf: FloatArray, W: FloatArray, w: FloatArray,
                  tau_grav: FloatArray | None = None) -> FloatArray:
    """τ_m of eq. (36a): ``τ_m = J_mᵀ (K_pm e + K_vm ė) + τ_m,grav``, ``J_m = diag(I3, W) J_mf``.

    ``w`` is the generalized force ``K_pm e + K_vm ė`` (:func:`cartesian_wrench`, after the
    controller's wrench steps), computed as ``J_mfᵀ [w_v; Wᵀ w_o]``. ``W`` is the master's
    rate matrix of the orientation error (eq. 44; ``G_m`` of :class:`CouplingError`).
    """
    tau = _transpose_map(J_mf, W, w)
    return tau if tau_grav is None else tau + tau_grav


def slave_torque(J_sf: FloatArray, W: FloatArray, w: FloatArray,
                 tau_other: FloatArray | None = None) -> FloatArray:
    """τ_s of eq. (36b): ``τ_s = −J_sᵀ (K_ps e + K_vs ė) + τ_s,grav + τ_red``,
    ``J_s = diag(I3, W) J_sf``.

    ``w`` as in :func:`master_torque` (the slave's gains); ``tau_other`` is the sum of the
    joint torques that do not depend on the coupling, ``τ_red + τ_s,grav`` (eq. 28; a tick
    adds the safety machine's hold torque and the virtual walls' there), summed by the
    caller in that order and added last.
    """
    tau = -_transpose_map(J_sf, W, w)
    return tau if tau_other is None else tau_other + tau


def redundancy_torque(J_elb: FloatArray, k_elb: FloatArray, x_elb_des: FloatArray,
                      x_elb: FloatArray, k_damp: float, qd: FloatArray) -> FloatArray:
    """τ_red of eq. (28): ``J_redᵀ K_pselb (x_elb,des − x_elb) − k_damp q̇_s``.

    ``J_elb`` is the 3×n positional Jacobian of the elbow point (``J_red q̇ = Ĩ ẋ_elb``);
    ``k_elb`` the diagonal of the positive semi-definite K_pselb.
    """
    return J_elb.T @ (k_elb * (x_elb_des - x_elb)) - k_damp * qd
