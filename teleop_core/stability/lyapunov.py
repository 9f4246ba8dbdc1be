"""The Liapunov function of eq. (46) with eq. (60)'s environment term, and its rate
(eqs. 59, 63)."""

from __future__ import annotations

from dataclasses import astuple, dataclass

from teleop_core._types import FloatArray
from teleop_core._validate import as_array
from teleop_core.stability._common import _gain, _positive, _quad, _vector

__all__ = ["LyapunovTerms", "lyapunov", "lyapunov_rate"]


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


def _optional_term(e_name: str, e: FloatArray | None, k_name: str,
                   K: FloatArray | None) -> float:
    if e is None and K is None:
        return 0.0
    if e is None or K is None:
        raise ValueError(f"{e_name if e is None else k_name}: required when the other is given")
    x = _vector(e_name, e)
    return _quad(x, _gain(k_name, K, x.size))


def lyapunov(
    qd_m: FloatArray, M_m: FloatArray, qd_s: FloatArray, M_s: FloatArray, e: FloatArray,
    K_p1: FloatArray, alpha: float = 1.0, *,
    e_hand: FloatArray | None = None, K_p2: FloatArray | None = None,
    e_elb: FloatArray | None = None, K_pselb: FloatArray | None = None,
    e_env: FloatArray | None = None, K_psext: FloatArray | None = None,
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
    e_dot: FloatArray, K_vm: FloatArray, qd_s: FloatArray, k_damp: float, alpha: float = 1.0,
    *, xd_m: FloatArray | None = None, K_vhand: FloatArray | None = None,
    xd_s: FloatArray | None = None, K_vsext: FloatArray | None = None,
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
