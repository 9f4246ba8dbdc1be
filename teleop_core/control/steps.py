"""The steps a tick applies to the law's generalized force ``w`` before ``J_εᵀ``, in order.

Eqs. (36a/b) are ``τ = ±J_εᵀ w`` with ``w = K_p e + K_v ė``
(:func:`teleop_core.control.laws.cartesian_wrench`). Between the two a tick runs, in this
order (:meth:`teleop_core.control.side.SideController.shaped_wrench`):

1. :func:`scale_wrench`: the safety machine's gain ramp, ``w ← s w`` (engage/disengage);
2. :func:`add_force_feedback`: the master's force/torque-sensor feedback of Fig. 6a,
   ``w ← w + σ s f`` (σ = ±1 the side's sign, ``f = k_f F_s`` of :func:`force_feedback`);
3. the Cartesian wrench limit (:meth:`teleop_core.safety.limits.WrenchLimit.apply`);
4. :func:`passivity_step`: the passivity controller's damping on the side's port
   (beyond the paper, docs/passivity.md).

After ``J_εᵀ`` (and the side's own additions) come the joint-space steps: the velocity
limit's braking torque, the actuation mask, the torque limit (``SideController._finish``).
"""

from __future__ import annotations

import numpy as np

from teleop_core._types import ArrayLike, FloatArray
from teleop_core.control.passivity import PassivityLayer
from teleop_core.poses import PoseTwist

__all__ = ["add_force_feedback", "force_feedback", "passivity_step", "scale_wrench"]


def scale_wrench(w: FloatArray, gain_scale: float) -> FloatArray:
    """``s w``: the gain ramp of the safety machine (``w`` itself at ``s = 1``)."""
    return gain_scale * w if gain_scale != 1.0 else w


def force_feedback(gain: float, peer_wrench: ArrayLike) -> FloatArray:
    """``f = [k_f F_s; 0]`` (Fig. 6a, dashed): the force part of the slave's measured wrench,
    scaled by ``k_f``; moments are not fed back."""
    f = np.zeros(6)
    f[:3] = gain * np.asarray(peer_wrench, dtype=float)[:3]
    return f


def add_force_feedback(w: FloatArray, f: FloatArray, sign: float,
                       gain_scale: float) -> FloatArray:
    """``w + σ s f``: the feedback force added to the side's generalized force (``σ`` the
    side's sign, so that ``σ w`` is the force on the arm; ``s`` the gain ramp)."""
    return w + sign * gain_scale * f


def passivity_step(layer: PassivityLayer, w: FloatArray, sign: float, own: PoseTwist,
                   G: FloatArray, peer_energy_j: float) -> FloatArray:
    """The passivity controller on ``w``: the port's velocity is ``ν = J_ε q̇ = [v; G ω]``,
    the force on the arm ``σ w``; the layer takes the peer's ``E_in`` first
    (:meth:`PassivityLayer.observe_peer`), then damps ``σ w`` if the budget requires
    (:meth:`PassivityLayer.apply`)."""
    nu = np.concatenate((own.linear_m_per_s, G @ own.angular_rad_per_s))
    layer.observe_peer(peer_energy_j)
    return sign * layer.apply(sign * w, nu)
