"""The operator's hand holding the master: a spring-damper to a moving target, eq. (48).

The paper models the hand as ``F_hand = K_phand (x_m − x_des) + K_vhand ẋ_m`` (eq. 48), the
force the master exerts *on the hand* (it enters the master dynamics, eq. 47, as a load
``J_mfᵀ F_hand``). :meth:`HandModel.wrench` returns the opposite, the wrench exerted
**by the hand on the master's tool**, which is what the simulation applies:

    ``F = g (K_p (x_des − x_m) − K_v ẋ_m)``                         (N)
    ``M = g (K_o e_o − K_ω ω_m)``,   ``e_o = R_base_tool · 2 δε̂``    (N·m)

with ``δε = [δε̂; δε4]`` the Euler parameters of ``R_toolᵀ R_des`` (eq. 15, from the tool to
the target, expressed in the tool frame; sign chosen with δε4 ≥ 0, the short way round),
rotated into the base frame. ``2 δε̂ = 2 sin(θ/2) k`` equals the rotation vector ``θ k`` to
first order and saturates smoothly for large errors (it is the paper's orientation error).
``g ∈ [0, 1]`` is the grip: 1 = firm grip, 0 = the operator let go (no force at all).
Moments are about the tool point, all vectors in the master's base frame.
"""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from teleop_core._validate import as_array, as_unit_quaternion

__all__ = ["HandConfig", "HandModel"]


class HandConfig(BaseModel):
    """Impedance of a human hand holding a light master (eq. 48 gains, diagonal and equal).

    The defaults are in the range reported for a relaxed grip on a hand controller and were
    tuned on the simulated Kraft alone (friction off, 1 kHz): a 3 cm / 0.3 rad step of the
    target settles with 9-14% overshoot (damping ratio ~0.55), see docs/simulation.md.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    stiffness_n_per_m: float = Field(300.0, ge=0.0)
    damping_n_s_per_m: float = Field(20.0, ge=0.0)
    rot_stiffness_nm_per_rad: float = Field(3.0, ge=0.0)
    rot_damping_nm_s_per_rad: float = Field(0.15, ge=0.0)


class HandModel:
    """Evaluates the hand wrench of eq. (48) (sign: by the hand, on the tool)."""

    def __init__(self, config: HandConfig | None = None) -> None:
        self.config = config or HandConfig()

    def wrench(self, target_position, target_eps, grip: float, tool_pos, tool_eps,
               tool_twist) -> np.ndarray:
        """``[F; M]`` (6,) on the tool, base frame, moments about the tool point.

        ``target_position``/``target_eps``: where the hand wants the tool (x_des, ε_des);
        ``tool_pos``/``tool_eps``/``tool_twist``: the master tool's pose and ``[v; ω]``.
        Quaternions are scalar-last. ``grip`` must be in [0, 1].
        """
        x_des = as_array("target_position", target_position, (3,))
        e_des = as_unit_quaternion("target_eps", target_eps)
        x = as_array("tool_pos", tool_pos, (3,))
        e = as_unit_quaternion("tool_eps", tool_eps)
        twist = as_array("tool_twist", tool_twist, (6,))
        g = float(as_array("grip", grip, ()))
        if not 0.0 <= g <= 1.0:
            raise ValueError(f"grip: must be in [0, 1], got {g}")
        return self.wrench_unchecked(x_des, e_des, g, x, e, twist)

    def wrench_unchecked(self, x_des: np.ndarray, e_des: np.ndarray, g: float, x: np.ndarray,
                         e: np.ndarray, twist: np.ndarray) -> np.ndarray:
        """:meth:`wrench` without input checks (the simulation's per-physics-step path)."""
        c = self.config
        e_o = 2.0 * _orientation_error_base(e, e_des)
        out = np.empty(6)
        out[:3] = c.stiffness_n_per_m * (x_des - x) - c.damping_n_s_per_m * twist[:3]
        out[3:] = c.rot_stiffness_nm_per_rad * e_o - c.rot_damping_nm_s_per_rad * twist[3:]
        return g * out


def _orientation_error_base(e: np.ndarray, e_des: np.ndarray) -> np.ndarray:
    """``R_base_tool · δε̂`` with ``δε = relative(e, e_des)`` (eq. 15), δε4 ≥ 0.

    Computed as the vector part of ``ε_des ⊗ ε⁻¹`` (the same rotation seen in the base
    frame): ``v = e4 ε̂_des − e_des4 ε̂ − ε̂_des × ε̂``, scalar ``e4 e_des4 + ε̂_desᵀ ε̂``.
    """
    a1, a2, a3, a4 = e_des
    b1, b2, b3, b4 = e
    v = np.array([
        b4 * a1 - a4 * b1 - (a2 * b3 - a3 * b2),
        b4 * a2 - a4 * b2 - (a3 * b1 - a1 * b3),
        b4 * a3 - a4 * b3 - (a1 * b2 - a2 * b1),
    ])
    return -v if a4 * b4 + a1 * b1 + a2 * b2 + a3 * b3 < 0.0 else v
