"""One Cartesian axis of the lockstep loop with network delay: an exact linear discrete model.

Both arms are reduced to one translational axis ``u`` of the common frame (the slave's base):

* master: mass ``m_m`` (its Cartesian mass seen through the mapping, ``m/s²`` for scale s)
  held by the operator's hand, a spring-damper to a fixed point (eq. 48, gains over ``s²``);
* slave: mass ``m_s = uᵀ (J M⁻¹ Jᵀ)⁻¹ u``, in free space or on a wall (a spring-damper);
* coupling (eqs. 27, 36): ``F_s = K_ps (x_m(k−d₁) − x_s) + K_vs (v_m(k−d₁) − v_s) − b_c v_s``
  (``b_c``: the slave controller's joint damping at the tool) and
  ``F_m = K_pm (x_s(k−d₂) − x_m) + K_vm (v_s(k−d₂) − v_m) + k_f y(k−d₂)``, ``y`` the wrist
  sensor's contact force (optionally low-passed like :class:`sim_hw.ft_sensor.FTSensor`);
  both held over one control period.

Time is the lockstep tick ``T = period_s``: each tick both controllers read the states of
tick k, take the peer's sample of tick ``k − d`` and hold their force. The plant integrates
like pybullet (``integrator="semi_implicit"``): ``substeps`` steps ``h = T / substeps`` of
``v⁺ = v + h a``, ``x⁺ = x + h v⁺``, the hand and damping explicit, the contact implicit
(Bullet's soft contact is an ERP/CFM constraint), so the sensed contact force after a step is
``−k_e x⁺ − b_e v⁺``; ``"zoh"`` is the exact zero-order hold of the same continuous plant.

The closed loop is ``z_{k+1} = A z_k``, ``z = [s_m, s_s, c_m(k−1..k−d₁), c_s(k−1..k−d₂)]``
with the side states ``s_m = [x_m, v_m]``, ``s_s = [x_s, v_s(, y)]`` and ``c = g s`` the only
part of a sample the peer uses. Its characteristic polynomial is
``z^d a_m(z) a_s(z) − n_m(z) n_s(z)`` with ``d = d₁ + d₂`` (:func:`loop_polynomials`), so
stability depends only on the round trip (:mod:`teleop_core.stability.delay_margin`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

__all__ = ["AxisLoop", "SideAxis", "loop_polynomials", "side_tick", "spectral_radius",
           "state_matrix"]


def _nonneg(name: str, value: float, strict: bool = False) -> float:
    v = float(value)
    if not math.isfinite(v) or v < 0.0 or (strict and v == 0.0):
        raise ValueError(f"{name}: must be a finite number {'> 0' if strict else '>= 0'}, "
                         f"got {value}")
    return v


@dataclass(frozen=True)
class SideAxis:
    """One arm along the axis: mass and the forces local to its site (N/m, N·s/m).

    ``spring``/``damper`` act explicitly at every physics step (the operator's hand, viscous
    joint friction); ``contact_*`` is the environment, integrated implicitly.
    """

    mass_kg: float
    spring_n_per_m: float = 0.0
    damper_n_s_per_m: float = 0.0
    contact_stiffness_n_per_m: float = 0.0
    contact_damping_n_s_per_m: float = 0.0
    substeps: int = 1

    def __post_init__(self) -> None:
        _nonneg("mass_kg", self.mass_kg, strict=True)
        for name in ("spring_n_per_m", "damper_n_s_per_m", "contact_stiffness_n_per_m",
                     "contact_damping_n_s_per_m"):
            _nonneg(name, getattr(self, name))
        if int(self.substeps) != self.substeps or self.substeps < 1:
            raise ValueError(f"substeps: must be an integer >= 1, got {self.substeps}")


@dataclass(frozen=True)
class AxisLoop:
    """The coupled axis: both sides, the coupling gains along the axis, the control period,
    and the optional force-sensor feedback ``k_f`` (with its low-pass, None: unfiltered)."""

    master: SideAxis
    slave: SideAxis
    kp_master_n_per_m: float
    kv_master_n_s_per_m: float
    kp_slave_n_per_m: float
    kv_slave_n_s_per_m: float
    slave_damping_n_s_per_m: float = 0.0
    period_s: float = 0.001
    integrator: Literal["semi_implicit", "zoh"] = "semi_implicit"
    force_feedback_gain: float = 0.0
    sensor_lowpass_hz: float | None = None

    def __post_init__(self) -> None:
        for name in ("kp_master_n_per_m", "kv_master_n_s_per_m", "kp_slave_n_per_m",
                     "kv_slave_n_s_per_m", "slave_damping_n_s_per_m", "force_feedback_gain"):
            _nonneg(name, getattr(self, name))
        _nonneg("period_s", self.period_s, strict=True)
        if self.sensor_lowpass_hz is not None:
            _nonneg("sensor_lowpass_hz", self.sensor_lowpass_hz, strict=True)
        if self.integrator not in ("semi_implicit", "zoh"):
            raise ValueError(f"integrator: 'semi_implicit' or 'zoh', got {self.integrator!r}")

    def ticks(self, rtt_ms: float) -> int:
        """Whole ticks in a round trip of ``rtt_ms``."""
        return math.floor(rtt_ms / 1000.0 / self.period_s + 1e-9)

    def closed_sides(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                    np.ndarray]:
        """``(Ā_m, B_m, g_m, Ā_s, B_s, g_s)``: each side's tick map with its own feedback
        closed, and the row ``g`` whose product with a side's state is what the *peer* uses
        (``g_m = [K_ps, K_vs]``; ``g_s = [K_pm, K_vm(, k_f)]``)."""
        A_m, B_m = side_tick(self.master, self.period_s, self.integrator)
        A_s, B_s = side_tick(self.slave, self.period_s, self.integrator)
        own_s = [self.kp_slave_n_per_m, self.kv_slave_n_s_per_m + self.slave_damping_n_s_per_m]
        g_s = [self.kp_master_n_per_m, self.kv_master_n_s_per_m]
        if self.force_feedback_gain > 0.0:  # y⁺ = y + a (r s_s⁺ − y), r s = −k_e x − b_e v
            fc = self.sensor_lowpass_hz
            a = 1.0 if fc is None else 1.0 - math.exp(-2.0 * math.pi * fc * self.period_s)
            r = -np.array([self.slave.contact_stiffness_n_per_m,
                           self.slave.contact_damping_n_s_per_m])
            A_s = np.block([[A_s, np.zeros((2, 1))], [a * (r @ A_s), np.array([[1.0 - a]])]])
            B_s = np.append(B_s, a * (r @ B_s))
            own_s, g_s = [*own_s, 0.0], [*g_s, self.force_feedback_gain]
        own_m = np.array([self.kp_master_n_per_m, self.kv_master_n_s_per_m])
        g_m = np.array([self.kp_slave_n_per_m, self.kv_slave_n_s_per_m])
        return (A_m - np.outer(B_m, own_m), B_m, g_m,
                A_s - np.outer(B_s, own_s), B_s, np.array(g_s))


def _expm(M: np.ndarray) -> np.ndarray:
    """Matrix exponential of a small matrix: scaling and squaring of a Taylor series."""
    norm = float(np.abs(M).sum(axis=1).max())
    j = max(0, math.ceil(math.log2(norm)) + 1) if norm > 0.0 else 0
    X = M / 2.0**j
    out, term = np.eye(M.shape[0]), np.eye(M.shape[0])
    for i in range(1, 20):
        term = term @ X / i
        out = out + term
    for _ in range(j):
        out = out @ out
    return out


def side_tick(side: SideAxis, period_s: float, integrator: str = "semi_implicit",
              ) -> tuple[np.ndarray, np.ndarray]:
    """``(A, B)`` of one control period, ``[x; v]⁺ = A [x; v] + B u`` with ``u`` held."""
    m, k_l, b_l = side.mass_kg, side.spring_n_per_m, side.damper_n_s_per_m
    k_e, b_e = side.contact_stiffness_n_per_m, side.contact_damping_n_s_per_m
    if integrator == "zoh":
        C = np.zeros((3, 3))
        C[0, 1] = 1.0
        C[1] = [-(k_l + k_e) / m, -(b_l + b_e) / m, 1.0 / m]
        E = _expm(C * period_s)
        return E[:2, :2], E[:2, 2]
    h = period_s / side.substeps
    den = m + h * b_e + h * h * k_e
    # m (v⁺ − v) = h (u − k_l x − b_l v − k_e x⁺ − b_e v⁺),  x⁺ = x + h v⁺
    v_row = np.array([-h * (k_l + k_e), m - h * b_l]) / den
    S = np.vstack([np.array([1.0, 0.0]) + h * v_row, v_row])
    T = np.array([h * h, h]) / den
    A, B = np.eye(2), np.zeros(2)
    for _ in range(side.substeps):
        A, B = S @ A, S @ B + T
    return A, B


def state_matrix(loop: AxisLoop, ticks_m2s: int, ticks_s2m: int) -> np.ndarray:
    """The closed loop's ``A`` for one-way delays ``d₁`` (master to slave) and ``d₂`` (slave
    to master) in ticks (0: the peer's sample of the same tick)."""
    d1, d2 = int(ticks_m2s), int(ticks_s2m)
    if d1 < 0 or d2 < 0 or d1 != ticks_m2s or d2 != ticks_s2m:
        raise ValueError(f"ticks: one-way delays must be integers >= 0, got {ticks_m2s}, "
                         f"{ticks_s2m}")
    Am, Bm, gm, As, Bs, gs = loop.closed_sides()
    nm, ns = len(Bm), len(Bs)
    m_, s_ = slice(0, nm), slice(nm, nm + ns)
    rm, rs = nm + ns, nm + ns + d1  # first register entries of c_m and of c_s
    A = np.zeros((rs + d2, rs + d2))
    A[m_, m_], A[s_, s_] = Am, As
    if d2 == 0:
        A[m_, s_] += np.outer(Bm, gs)
    else:
        A[m_, rs + d2 - 1] = Bm
    if d1 == 0:
        A[s_, m_] += np.outer(Bs, gm)
    else:
        A[s_, rm + d1 - 1] = Bs
    for r, d, src, g in ((rm, d1, m_, gm), (rs, d2, s_, gs)):
        if d:
            A[r, src] = g
            A[r + 1 + np.arange(d - 1), r + np.arange(d - 1)] = 1.0
    return A


def spectral_radius(loop: AxisLoop, rtt_ticks: int) -> float:
    """Largest eigenvalue modulus of :func:`state_matrix` for a round trip of ``rtt_ticks``
    (split as evenly as possible; only the sum matters)."""
    d = int(rtt_ticks)
    return float(np.abs(np.linalg.eigvals(state_matrix(loop, d - d // 2, d // 2))).max())


def loop_polynomials(loop: AxisLoop) -> tuple[np.ndarray, np.ndarray]:
    """Coefficients (highest power first) of ``a = a_m a_s`` and ``n = n_m n_s``, with
    ``a_i = det(zI − Ā_i)`` and ``n_i = g_i adj(zI − Ā_i) B_i = det(zI − Ā_i + B_i g_i) −
    a_i`` (the matrix determinant lemma); the loop's poles are the roots of ``z^d a − n``."""
    Am, Bm, gm, As, Bs, gs = loop.closed_sides()
    a: np.ndarray = np.ones(1)
    n: np.ndarray = np.ones(1)
    for A, B, g in ((Am, Bm, gm), (As, Bs, gs)):
        char = np.real(np.poly(A))
        a = np.polymul(a, char)
        n = np.polymul(n, (np.real(np.poly(A - np.outer(B, g))) - char)[1:])
    return a, n
