"""The delay margin of :class:`teleop_core.stability.delay.AxisLoop`: the smallest round trip
(in ticks) at which the closed loop's spectral radius exceeds 1.

Eigenvalues of a state matrix of ``4 + d`` rows cost ``O(d³)`` each, too much to try every
round trip up to a second. The characteristic polynomial ``p(z) = z^d a(z) − n(z)``
(:func:`~teleop_core.stability.delay.loop_polynomials`) is cheap to evaluate, so every round
trip is screened with the argument principle (the number of roots inside the unit circle is
the winding number of ``p(e^{jθ})``), and the first one it flags is confirmed with the
eigenvalues. If ``|n/a| < 1`` on the whole unit circle (and the sides alone are stable), no
delay can destabilise the loop (Rouché's theorem): :func:`loop_gain_peak`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from teleop_core.stability.delay import (
    AxisLoop,
    _nonneg,
    loop_polynomials,
    spectral_radius,
    state_matrix,
)

__all__ = ["DelayMarginResult", "delay_margin", "loop_gain_peak", "unstable_roots"]

#: Spectral radius above 1 + this counts as unstable (round-off of a marginal root).
RADIUS_TOLERANCE = 1e-9


def _phase_change(p: Callable[[np.ndarray], np.ndarray], theta: np.ndarray,
                  depth: int = 8) -> float:
    """Change of ``arg p(θ)`` along ``theta``; steps of more than 1 rad (a root close to the
    circle) are resampled 32 times finer, up to ``depth`` times."""
    values = p(theta)
    steps = np.angle(values[1:] / values[:-1])
    if depth > 0:
        for i in np.nonzero(np.abs(steps) > 1.0)[0]:
            steps[i] = _phase_change(p, np.linspace(theta[i], theta[i + 1], 33), depth - 1)
    return float(steps.sum())


def unstable_roots(loop: AxisLoop, rtt_ticks: int) -> int:
    """Roots of ``z^d a − n`` outside the unit circle, by the argument principle on
    ``|z| = 1`` (cheap for any d; ambiguous only for a root on the circle)."""
    d = int(rtt_ticks)
    a, n = loop_polynomials(loop)

    def p(theta: np.ndarray) -> np.ndarray:
        z = np.exp(1j * theta)
        return np.exp(1j * d * theta) * np.polyval(a, z) - np.polyval(n, z)

    degree = d + len(a) - 1
    theta = np.linspace(0.0, 2.0 * np.pi, 16 * degree + 1025)
    return degree - round(_phase_change(p, theta) / (2.0 * np.pi))


def loop_gain_peak(loop: AxisLoop, points: int = 32768) -> float:
    """``max |n / a|`` on the unit circle. Below 1 (with both sides stable alone), the loop
    is stable for every delay (Rouché's theorem)."""
    a, n = loop_polynomials(loop)
    z = np.exp(1j * np.linspace(0.0, np.pi, points))
    return float(np.max(np.abs(np.polyval(n, z)) / np.abs(np.polyval(a, z))))


@dataclass(frozen=True)
class DelayMarginResult:
    """``rtt_ms``/``rtt_ticks``: the smallest unstable round trip (None: stable up to
    ``max_rtt_ms``); ``frequency_hz`` and ``radius_at_margin``: the growing oscillation
    there; ``loop_gain_peak`` < 1 means stable for every delay; ``spectral_radius_by_rtt``:
    (rtt_ms, ρ) at the requested round trips and at the margin and the tick before it."""

    rtt_ms: float | None
    rtt_ticks: int | None
    frequency_hz: float | None
    radius_at_margin: float | None
    zero_delay_radius: float
    loop_gain_peak: float
    max_rtt_ms: float
    spectral_radius_by_rtt: tuple[tuple[float, float], ...]


def _unstable(loop: AxisLoop, d: int) -> bool:
    return spectral_radius(loop, d) > 1.0 + RADIUS_TOLERANCE


def delay_margin(loop: AxisLoop, max_rtt_ms: float = 1000.0,
                 curve_rtts_ms: tuple[float, ...] = (0.0, 10.0, 20.0, 50.0, 100.0, 200.0),
                 ) -> DelayMarginResult:
    """Screen every round trip of 0..``max_rtt_ms`` with :func:`unstable_roots`, confirm the
    first unstable one with :func:`spectral_radius` (stepping back while the tick before is
    unstable too), and evaluate ρ at ``curve_rtts_ms`` (those up to ``max_rtt_ms``)."""
    dt_ms = loop.period_s * 1000.0
    top = loop.ticks(_nonneg("max_rtt_ms", max_rtt_ms))
    margin = None
    for d in range(top + 1):
        if unstable_roots(loop, d) > 0 and _unstable(loop, d):
            margin = d
            while margin > 0 and _unstable(loop, margin - 1):
                margin -= 1
            break
    ticks = {loop.ticks(r) for r in curve_rtts_ms if 0.0 <= r <= max_rtt_ms}
    if margin is not None:
        ticks |= {max(margin - 1, 0), margin}
    curve = tuple((d * dt_ms, spectral_radius(loop, d)) for d in sorted(ticks))
    freq = radius = None
    if margin is not None:
        eig = np.linalg.eigvals(state_matrix(loop, margin - margin // 2, margin // 2))
        dominant = eig[np.argmax(np.abs(eig))]
        radius = float(abs(dominant))
        freq = abs(float(np.angle(dominant))) / (2.0 * np.pi * loop.period_s)
    return DelayMarginResult(
        rtt_ms=None if margin is None else margin * dt_ms,
        rtt_ticks=margin,
        frequency_hz=freq,
        radius_at_margin=radius,
        zero_delay_radius=spectral_radius(loop, 0),
        loop_gain_peak=loop_gain_peak(loop),
        max_rtt_ms=float(max_rtt_ms),
        spectral_radius_by_rtt=curve,
    )
