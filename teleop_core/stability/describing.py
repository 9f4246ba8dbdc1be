"""Describing functions of the preload function and of Coulomb friction, and the
limit-cycle check of one master joint with the PLF (Fig. 5, eqs. 64-65)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from teleop_core._types import ArrayLike
from teleop_core._validate import as_array
from teleop_core.stability._common import _positive, _vector

__all__ = [
    "LimitCycleResult",
    "coulomb_describing_function",
    "limit_cycle_check",
    "plf_describing_function",
    "preload_describing_function",
]


def preload_describing_function(amplitude: ArrayLike, preload: float, threshold: float = 0.0,
                                ) -> np.ndarray:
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


def plf_describing_function(amplitude: ArrayLike, preload: float, threshold: float = 0.0,
                            ) -> np.ndarray:
    """Describing function of the whole PLF, ``u + preload · s(u)``: ``1 + n_preload(A)``."""
    return 1.0 + preload_describing_function(amplitude, preload, threshold)


def coulomb_describing_function(velocity_amplitude: ArrayLike, coulomb: float) -> np.ndarray:
    """Coulomb friction ``F_c sign(θ̇)`` as an equivalent viscous gain: ``4 F_c / (π A_v)``,
    A_v the velocity amplitude (A ω for θ = A sin ωt). Stiction is not seen by a single
    sinusoid except through this Coulomb level; the gain is real and positive."""
    return 4.0 * float(coulomb) / (math.pi * np.asarray(velocity_amplitude, dtype=np.float64))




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

    def n_plf(self, A: np.ndarray, w: np.ndarray | float) -> np.ndarray:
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
    Kp: float, Kv: float, KT: float, J_L: float, K_vf: float, preload: float, *,
    coulomb: float = 0.0, threshold: float = 0.0, amplitudes_rad: ArrayLike | None = None,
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
