"""The coupling law held at the hardware: its joint-space linearisation (eq. 36b about q_ref).

A torque computed from the state at tick k and applied later, against a state that has
moved on, acts with an extra delay; on the slave's wrist (A7, the smallest inertia) one extra
tick of delay, sustained, is enough to make the stiffness loop oscillate at tens of rad/s
(docs/performance.md). The controller therefore sends, with its torque, the law's
linearisation about the state it used, and the hardware applies, at every tick, against its
own fresh state (what KUKA FRI's and Franka's joint impedance do):

    τ = τ_ff − K_q (q − q_ref) − D_q (q̇ − q̇_ref),
    K_q = J_εᵀ diag(g K_p) J_ε = S_Kᵀ S_K,   D_q = J_εᵀ diag(g K_v) J_ε = S_Dᵀ S_D,

with J_ε = diag(I, G) J_f the Jacobian of the coupling error ``[Δx; δε̂]`` (eqs. 36b, 40)
and g the safety machine's gain scale. The first-order terms of e and ė in q and q̇ are
exactly those (e = x_peer − x(q), ė = v_peer − J_ε q̇; the dropped terms carry ∂J/∂q times the
wrench, zero at equilibrium). The stiffness and damping travel as their factors
``S = diag(√(g k)) J_ε`` (6 × n): whatever the bytes, K_q and D_q are then symmetric and
positive semi-definite, so a held command can only pull the arm back to q_ref, never push
it away. When the state is the one the law used (every lockstep tick, every punctual
realtime tick) the correction is exactly zero and the torque is τ_ff bit for bit.

Arrays: ``q_ref``, ``qd_ref`` (n,) rad and rad/s; ``stiffness_factor`` (6, n) in
√(N/m)·m/rad rows for position, √(N·m)/rad rows for δε̂; ``damping_factor`` likewise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["JointImpedance", "task_impedance"]


@dataclass(frozen=True)
class JointImpedance:
    """The law's linearisation about ``(q_ref, qd_ref)``: K_q = S_Kᵀ S_K, D_q = S_Dᵀ S_D."""

    q_ref: np.ndarray
    qd_ref: np.ndarray
    stiffness_factor: np.ndarray
    damping_factor: np.ndarray

    def correction(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """``−K_q (q − q_ref) − D_q (q̇ − q̇_ref)``; zeros (exactly) at the reference state."""
        dq = q - self.q_ref
        dqd = qd - self.qd_ref
        S_K, S_D = self.stiffness_factor, self.damping_factor
        return -(S_K.T @ (S_K @ dq)) - S_D.T @ (S_D @ dqd)

    def as_vector(self) -> np.ndarray:
        """The wire form (docs/protocol.md, TorqueCommand ``impedance``): ``[q_ref, qd_ref,
        S_K row-major, S_D row-major]``, 14 n values."""
        return np.concatenate((self.q_ref, self.qd_ref, self.stiffness_factor.ravel(),
                               self.damping_factor.ravel()))

    @classmethod
    def from_vector(cls, values: np.ndarray, dof: int) -> JointImpedance:
        """The inverse of :meth:`as_vector` (views of ``values``)."""
        n = dof
        return cls(values[:n], values[n:2 * n], values[2 * n:8 * n].reshape(6, n),
                   values[8 * n:14 * n].reshape(6, n))

    def torque(self, tau_ff: np.ndarray, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """The torque to apply now: ``tau_ff`` itself when the state is the reference."""
        if np.array_equal(q, self.q_ref) and np.array_equal(qd, self.qd_ref):
            return tau_ff
        return tau_ff + self.correction(q, qd)


def task_impedance(J_eps: np.ndarray, kp: np.ndarray, kv: np.ndarray, gain_scale: float,
                   q: np.ndarray, qd: np.ndarray) -> JointImpedance:
    """The linearisation of ``τ = J_εᵀ g (K_p e + K_v ė)`` about ``(q, q̇)`` (``J_eps`` (6, n)
    the error's Jacobian there, ``kp``/``kv`` (6,) diagonal gains, ``gain_scale`` g ≥ 0)."""
    g = max(float(gain_scale), 0.0)
    J = np.asarray(J_eps, dtype=float)
    return JointImpedance(
        np.array(q, dtype=float), np.array(qd, dtype=float),
        np.sqrt(g * np.asarray(kp, dtype=float))[:, None] * J,
        np.sqrt(g * np.asarray(kv, dtype=float))[:, None] * J,
    )
