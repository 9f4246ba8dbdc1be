"""Stability measures of the paper: the Liapunov function (eqs. 46, 59-63), the mean eigenvalue
of the linearised slave (eqs. 34-35) and the describing-function limit-cycle check of the
single master joint with the preload function (Fig. 5, eqs. 64-65).

Gains are accepted as 1-D arrays (the diagonal, as in eqs. 18-19 and 29-30) or full matrices.
"""

from __future__ import annotations

import math
from dataclasses import astuple, dataclass

import numpy as np

from teleop_core._validate import as_array

__all__ = [
    "LimitCycleResult",
    "LyapunovTerms",
    "coulomb_describing_function",
    "limit_cycle_check",
    "linearised_slave",
    "lyapunov",
    "lyapunov_rate",
    "mean_eigenvalue",
    "plf_describing_function",
    "preload_describing_function",
]


def _vector(name: str, value) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: not a numeric array ({exc})") from None
    if arr.ndim != 1:
        raise ValueError(f"{name}: expected a 1-D array, got shape {arr.shape}")
    return as_array(name, arr, arr.shape)


def _gain(name: str, value, k: int) -> np.ndarray:
    """A k×k gain matrix from a diagonal (shape (k,)) or a full matrix (k, k)."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 1:
        return np.diag(as_array(name, arr, (k,)))
    return as_array(name, arr, (k, k))


def _quad(x: np.ndarray, K: np.ndarray) -> float:
    return 0.5 * float(x @ K @ x)


def _positive(name: str, value: float, strict: bool = True) -> float:
    v = float(as_array(name, value, ()))
    if v < 0.0 or (strict and v == 0.0):
        raise ValueError(f"{name}: must be {'> 0' if strict else '>= 0'}, got {v}")
    return v


# ---------------------------------------------------------------- Liapunov function


@dataclass(frozen=True)
class LyapunovTerms:
    """The terms of L (eq. 46, augmented by eq. 60); ``total`` is their sum."""

    kinetic_master: float
    kinetic_slave: float
    coupling: float
    hand: float
    elbow: float
    environment: float

    @property
    def total(self) -> float:
        return float(sum(astuple(self)))


def _optional_term(e_name: str, e, k_name: str, K) -> float:
    if e is None and K is None:
        return 0.0
    if e is None or K is None:
        raise ValueError(f"{e_name if e is None else k_name}: required when the other is given")
    x = _vector(e_name, e)
    return _quad(x, _gain(k_name, K, x.size))


def lyapunov(
    qd_m, M_m, qd_s, M_s, e, K_p1, alpha: float = 1.0, *, e_hand=None, K_p2=None,
    e_elb=None, K_pselb=None, e_env=None, K_psext=None,
) -> LyapunovTerms:  # fmt: skip
    """L of eq. (46) with the environment term of eq. (60), from the current states:

    ``L = ½ q̇_mᵀ M_m q̇_m + ½ α q̇_sᵀ M_s q̇_s + ½ eᵀ K_p1 e + ½ e_handᵀ K_p2 e_hand
    + ½ α e_elbᵀ K_pselb e_elb + ½ α e_envᵀ K_psext e_env``

    * ``e = [Δx; δε̂]`` (x̂_s − x̂_m and eq. 15), ``K_p1 = K_pm = α K_ps`` (eq. 55).
    * ``e_hand = x_des − x_m``, the operator's hand spring, ``K_p2 = K_phand`` (eq. 57).
    * ``e_elb = x̂_elb^des − x̂_elb``; the elbow gain is ``K_elb = α K_pselb`` (eq. 58).
    * ``e_env = x_s − x_E``; eq. (60)'s ``K_p3 = α K_psext`` (eq. 62).

    The optional pairs default to zero (absent). With the gain relations above and the
    passive hand/environment models, dL/dt is :func:`lyapunov_rate` ≤ 0 (eqs. 59, 63).
    """
    a = _positive("alpha", alpha)
    qm, qs = _vector("qd_m", qd_m), _vector("qd_s", qd_s)
    ev = _vector("e", e)
    return LyapunovTerms(
        kinetic_master=_quad(qm, as_array("M_m", M_m, (qm.size, qm.size))),
        kinetic_slave=a * _quad(qs, as_array("M_s", M_s, (qs.size, qs.size))),
        coupling=_quad(ev, _gain("K_p1", K_p1, ev.size)),
        hand=_optional_term("e_hand", e_hand, "K_p2", K_p2),
        elbow=a * _optional_term("e_elb", e_elb, "K_pselb", K_pselb),
        environment=a * _optional_term("e_env", e_env, "K_psext", K_psext),
    )


def lyapunov_rate(
    e_dot, K_vm, qd_s, k_damp: float, alpha: float = 1.0, *, xd_m=None, K_vhand=None,
    xd_s=None, K_vsext=None,
) -> float:  # fmt: skip
    """dL/dt predicted by eqs. (59) and (63) (≤ 0: the dissipation of the closed loop):

    ``−ẋ_mᵀ K_vhand ẋ_m − α ẋ_sᵀ K_vsext ẋ_s − ėᵀ K_vm ė − α k_damp q̇_sᵀ q̇_s``
    """
    a = _positive("alpha", alpha)
    kd = _positive("k_damp", k_damp, strict=False)
    ed, qs = _vector("e_dot", e_dot), _vector("qd_s", qd_s)
    rate = -2.0 * _quad(ed, _gain("K_vm", K_vm, ed.size)) - a * kd * float(qs @ qs)
    rate -= 2.0 * _optional_term("xd_m", xd_m, "K_vhand", K_vhand)
    rate -= 2.0 * a * _optional_term("xd_s", xd_s, "K_vsext", K_vsext)
    return rate


# ---------------------------------------------------------------- mean eigenvalue


def linearised_slave(M_s, J_s, K_ps, K_vs, k_damp: float) -> np.ndarray:
    """The 2n×2n first-order form of eq. (34), state ``[δq_s; δq̇_s]``:

    ``[[0, I], [−M⁻¹ Jᵀ K_ps J, −M⁻¹ (Jᵀ K_vs J + k_damp I)]]``
    """
    M, J, Kp, D = _slave_terms(M_s, J_s, K_vs, k_damp, K_ps)
    n = M.shape[0]
    top = np.hstack([np.zeros((n, n)), np.eye(n)])
    bottom = np.hstack([-np.linalg.solve(M, J.T @ Kp @ J), -np.linalg.solve(M, D)])
    return np.vstack([top, bottom])


def mean_eigenvalue(M_s, J_s, K_vs, k_damp: float) -> float:
    """σ of eq. (35): ``−trace(M_s⁻¹ J_sᵀ K_vs J_s + k_damp M_s⁻¹) / (2n)``.

    The mean of the 2n eigenvalues of :func:`linearised_slave` (the trace of that matrix over
    2n), whatever K_ps: the average damping of the slave [Asada,87].
    """
    M, _, _, D = _slave_terms(M_s, J_s, K_vs, k_damp, None)
    return -float(np.trace(np.linalg.solve(M, D))) / (2 * M.shape[0])


def _slave_terms(M_s, J_s, K_vs, k_damp, K_ps):
    J = np.asarray(J_s, dtype=np.float64)
    if J.ndim != 2:
        raise ValueError(f"J_s: expected a 2-D (k, n) array, got shape {J.shape}")
    J = as_array("J_s", J, J.shape)
    k, n = J.shape
    M = as_array("M_s", M_s, (n, n))
    D = J.T @ _gain("K_vs", K_vs, k) @ J + _positive("k_damp", k_damp, False) * np.eye(n)
    Kp = None if K_ps is None else _gain("K_ps", K_ps, k)
    return M, J, Kp, D


# ---------------------------------------------------------------- describing functions


def preload_describing_function(amplitude, preload, threshold: float = 0.0):
    """Describing function of the preload part of the PLF (the ``± preload · s(u)`` term).

    With ``threshold = 0`` it is an ideal relay of height P: ``n(A) = 4 P / (π A)``. With the
    linear blend of :class:`teleop_core.friction.PreloadFunction` it is a saturation of slope
    ``k = P/δ`` (δ = threshold): ``k`` for A ≤ δ, else ``(2k/π)(asin(δ/A) + (δ/A)√(1−(δ/A)²))``.
    Real and positive for every A > 0 [Gelb,68].
    """
    A = np.asarray(amplitude, dtype=np.float64)
    P, d = float(preload), float(threshold)
    if d <= 0.0:
        return 4.0 * P / (math.pi * A)
    # written as (2P/(πA)) (asin(r)/r + √(1−r²)), r = δ/A, so that a tiny δ gives the relay
    r = np.minimum(d / np.maximum(A, d), 1.0)
    asin_over_r = np.where(r > 1e-8, np.arcsin(r) / np.where(r > 1e-8, r, 1.0), 1.0 + r * r / 6)
    outside = (2.0 * P / (math.pi * A)) * (asin_over_r + np.sqrt(1.0 - r * r))
    return np.where(A > d, outside, P / d)


def plf_describing_function(amplitude, preload, threshold: float = 0.0):
    """Describing function of the whole PLF, ``u + preload · s(u)``: ``1 + n_preload(A)``."""
    return 1.0 + preload_describing_function(amplitude, preload, threshold)


def coulomb_describing_function(velocity_amplitude, coulomb):
    """Coulomb friction ``F_c sign(θ̇)`` as an equivalent viscous gain: ``4 F_c / (π A_v)``,
    A_v the velocity amplitude (A ω for θ = A sin ωt). Stiction is not seen by a single
    sinusoid except through this Coulomb level; the gain is real and positive."""
    return 4.0 * float(coulomb) / (math.pi * np.asarray(velocity_amplitude, dtype=np.float64))


# ---------------------------------------------------------------- limit cycles (eqs. 64-65)


@dataclass(frozen=True)
class LimitCycleResult:
    """Outcome of :func:`limit_cycle_check`.

    ``residuals`` = (eq. 64 damping balance, eq. 65 stiffness balance) at the predicted limit
    cycle, or, when there is none, at the scanned amplitude where the damping is smallest.
    ``damping_margin`` is that smallest effective damping (N·m·s/rad): > 0 means no limit
    cycle. ``stable`` tells whether the predicted cycle attracts nearby amplitudes.
    """

    exists: bool
    amplitude_rad: float
    frequency_rad_s: float
    stable: bool | None
    residuals: tuple[float, float]
    damping_margin: float


@dataclass(frozen=True)
class _JointLoop:
    kp: float
    kv: float
    kt: float
    jl: float
    kvf: float
    preload: float
    coulomb: float
    threshold: float

    def n_plf(self, A: np.ndarray, w) -> np.ndarray:
        return plf_describing_function(
            A * np.hypot(self.kp, self.kv * w), self.preload, self.threshold
        )

    def balance(self, A: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(eq. 64 residual, eq. 65 residual, ω) with ω solving eq. (65) for each amplitude."""
        lo = np.zeros_like(A)
        hi = np.sqrt(self.kp * self.kt * self.n_plf(A, 0.0) / self.jl)
        for _ in range(80):  # J ω² increases with ω, K_p KT N(A_u(ω)) does not: bisection
            mid = 0.5 * (lo + hi)
            above = self.jl * mid**2 >= self.kp * self.kt * self.n_plf(A, mid)
            lo, hi = np.where(above, lo, mid), np.where(above, mid, hi)
        w = 0.5 * (lo + hi)
        n = self.n_plf(A, w)
        r64 = self.kvf + coulomb_describing_function(A * w, self.coulomb) + self.kt * self.kv * n
        return r64, self.kp * self.kt * n - self.jl * w**2, w


def limit_cycle_check(
    Kp, Kv, KT, J_L, K_vf, preload, *, coulomb=0.0, threshold=0.0, amplitudes_rad=None
) -> LimitCycleResult:
    """Describing-function test for a limit cycle of one master joint with the PLF (Fig. 5).

    Model: ``J_L θ̈ + K_vf θ̇ + NLF(θ̇) = KT · PLF(u)``, ``u = −K_p θ − K_v θ̇`` (θ_des = 0,
    no load torque), NLF = Coulomb friction, PLF with ``preload`` and blend ``threshold`` in
    the units of u. With θ = A sin ωt the PLF sees amplitude ``A_u = A √(K_p² + (K_v ω)²)``
    and N = :func:`plf_describing_function`. Harmonic balance:

    * eq. (65), in phase:   ``K_p KT N(A_u) − J_L ω² = 0``
    * eq. (64), quadrature: ``K_vf + n_C(A ω) + KT K_v N(A_u) = 0``

    (the OCR of eqs. 64-65 is garbled; this is the balance they express). All describing
    functions are real and positive, so with K_vf ≥ 0 eq. (64) has no root with A > 0: no
    limit cycle, the paper's conclusion. A negative ``K_vf`` stands for what the model leaves
    out (backlash, transport delay, phase lag between command and torque), which act as
    negative damping; then a root, hence a limit cycle, can appear.

    Amplitudes are scanned on ``amplitudes_rad`` (default 1e-9..1e3 rad, log-spaced); the
    first root is refined by bisection.
    """
    nonneg = {"Kv": Kv, "preload": preload, "coulomb": coulomb, "threshold": threshold}
    v = {k: _positive(k, x) for k, x in {"Kp": Kp, "KT": KT, "J_L": J_L}.items()}
    v |= {k: _positive(k, x, strict=False) for k, x in nonneg.items()}
    loop = _JointLoop(v["Kp"], v["Kv"], v["KT"], v["J_L"], float(as_array("K_vf", K_vf, ())),
                      v["preload"], v["coulomb"], v["threshold"])  # fmt: skip
    if amplitudes_rad is None:
        grid = np.logspace(-9.0, 3.0, 481)
    else:
        grid = _vector("amplitudes_rad", amplitudes_rad)
        if grid.size < 2 or np.any(grid <= 0.0):
            raise ValueError("amplitudes_rad: need at least two amplitudes, all > 0")
    g = loop.balance(grid)[0]
    if not np.all(np.isfinite(g)):
        raise ValueError("threshold: preload/threshold overflows on the scanned amplitudes")
    i_min = int(np.argmin(g))
    cross = np.nonzero(np.sign(g[:-1]) * np.sign(g[1:]) < 0)[0]
    if cross.size == 0:
        r64, r65, _ = loop.balance(grid[i_min : i_min + 1])
        residuals = (float(r64[0]), float(r65[0]))
        return LimitCycleResult(False, math.nan, math.nan, None, residuals, float(g[i_min]))
    i = int(cross[0])
    lo, hi = math.log(grid[i]), math.log(grid[i + 1])
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        same = np.sign(loop.balance(np.array([math.exp(mid)]))[0][0]) == np.sign(g[i])
        lo, hi = (mid, hi) if same else (lo, mid)
    A = math.exp(0.5 * (lo + hi))
    r64, r65, w = loop.balance(np.array([A]))
    residuals = (float(r64[0]), float(r65[0]))
    return LimitCycleResult(True, A, float(w[0]), bool(g[i] < 0.0), residuals, float(g[i_min]))
