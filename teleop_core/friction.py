"""Joint friction of the Kraft master and its compensation (paper, Figs. 3-5, eqs. 64-65).

* :class:`Deadband` is the measured response of Fig. 3: each actuated Kraft joint produces no
  torque for commands within about ±10% of its range, and a shifted unit-slope line outside.
* :class:`PreloadFunction` (PLF, Fig. 4) is the inverse of a deadband [Gelb,68]: it adds
  ±preload in the direction of the command, so that PLF followed by the deadband is the
  identity (outside a small blend zone around zero, see below).
* :func:`kraft_default_preload` gives the paper's settings: ~10% on joints 1-3, ~5% on wrist
  pitch and yaw (joints 4-5, reduced "to avoid a chattering at the switching line between plus
  and minus preload"), 0 on wrist roll (joint 6, not actuated).
* :class:`JointFriction` is a Coulomb + stiction + viscous model (Karnopp form) for simulation
  and analysis; its describing function is in :mod:`teleop_core.stability`.

All models are per joint (tuples of length n, one entry per joint), frozen, and vectorised:
calls take arrays whose last axis is the joint axis (shape ``(n,)`` or ``(..., n)``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from teleop_core._types import ArrayLike

__all__ = ["Deadband", "JointFriction", "PreloadFunction", "kraft_default_preload"]

#: Kraft defaults as fractions of each joint's torque limit (joints 1..6), see module doc.
KRAFT_PRELOAD_FRACTIONS = (0.10, 0.10, 0.10, 0.05, 0.05, 0.0)
#: Default blend half-width as a fraction of each joint's torque limit.
KRAFT_THRESHOLD_FRACTION = 0.01


def _per_joint(name: str, value: ArrayLike, n: int | None = None) -> tuple[float, ...]:
    """Finite, non-negative per-joint values as a tuple; a scalar is broadcast to ``n``."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: not a numeric array ({exc})") from None
    if arr.ndim == 0 and n is not None:
        arr = np.full(n, float(arr))
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"{name}: expected a non-empty 1-D per-joint array, got shape {arr.shape}")
    if n is not None and arr.size != n:
        raise ValueError(f"{name}: expected {n} joints, got {arr.size}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name}: contains non-finite values")
    if np.any(arr < 0.0):
        raise ValueError(f"{name}: must be non-negative, got {arr.tolist()}")
    return tuple(float(x) for x in arr)


def _joint_array(name: str, value: ArrayLike, n: int) -> np.ndarray:
    """``value`` as a float array whose last axis has length ``n``, all finite."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: not a numeric array ({exc})") from None
    if arr.ndim == 0 or arr.shape[-1] != n:
        raise ValueError(f"{name}: expected shape ({n},) or (..., {n}), got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name}: contains non-finite values")
    return arr


def _frozen(values: tuple[float, ...]) -> np.ndarray:
    arr = np.array(values)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class PreloadFunction:
    """The preload function (PLF) of Fig. 4, per joint, in torque units.

    ``tau_out = tau_cmd + preload · s(tau_cmd)`` with ``s(t) = sign(t)`` for
    ``|t| ≥ threshold`` and ``s(t) = t / threshold`` inside (a linear blend).

    Why the blend: a pure sign switch jumps by 2·preload when the command crosses zero, so
    sensor noise on a joint that is nearly at rest makes the output chatter between ±preload
    (what the paper saw on wrist pitch and yaw). Inside ``±threshold_nm`` the output is a line
    through zero of slope ``1 + preload/threshold``: continuous, odd, monotone, and equal to
    the ideal PLF from ``|tau_cmd| = threshold`` on. ``threshold_nm = 0`` gives the ideal
    discontinuous PLF (with output 0 at exactly zero command).
    """

    preload_nm: tuple[float, ...]
    threshold_nm: tuple[float, ...] | float = 0.0
    _p: np.ndarray = field(init=False, repr=False, compare=False)
    _t: np.ndarray = field(init=False, repr=False, compare=False)
    _inv_t: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        p = _per_joint("preload_nm", self.preload_nm)
        t = _per_joint("threshold_nm", self.threshold_nm, len(p))
        object.__setattr__(self, "preload_nm", p)
        object.__setattr__(self, "threshold_nm", t)
        object.__setattr__(self, "_p", _frozen(p))
        object.__setattr__(self, "_t", _frozen(t))
        # 1/t; a zero threshold is an ideal switch: a 1e-12 N·m blend (finite, so 0·x = 0
        # and no overflow for any torque a law can produce).
        t_arr = np.array(t, dtype=float)
        inv_t = np.divide(1.0, t_arr, out=np.full_like(t_arr, 1e12), where=t_arr > 0.0)
        object.__setattr__(self, "_inv_t", _frozen(tuple(inv_t)))

    @property
    def n_joints(self) -> int:
        return len(self.preload_nm)

    def __call__(self, tau_cmd: ArrayLike) -> np.ndarray:
        """Compensated torque for ``tau_cmd`` (shape ``(n,)`` or ``(..., n)``)."""
        return self.apply_unchecked(_joint_array("tau_cmd", tau_cmd, self.n_joints))

    def apply_unchecked(self, tau: np.ndarray) -> np.ndarray:
        """:meth:`__call__` for a float array already known to be finite and of the right
        length (the controller's own output): the per-tick path."""
        blend = np.minimum(np.maximum(tau * self._inv_t, -1.0), 1.0)
        return tau + self._p * blend

    def in_blend_zone(self, tau_cmd: ArrayLike) -> np.ndarray:
        """True where ``|tau_cmd| < threshold`` (where PLF ∘ deadband is not the identity)."""
        tau = _joint_array("tau_cmd", tau_cmd, self.n_joints)
        return np.abs(tau) < self._t


@dataclass(frozen=True)
class Deadband:
    """Deadband of Fig. 3, per joint: ``0`` for ``|tau| ≤ width``, ``tau ∓ width`` outside.

    ``Deadband(w)(PreloadFunction(w, t)(tau)) == tau`` wherever ``|tau| ≥ t``.
    """

    width_nm: tuple[float, ...]
    _w: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        w = _per_joint("width_nm", self.width_nm)
        object.__setattr__(self, "width_nm", w)
        object.__setattr__(self, "_w", _frozen(w))

    @property
    def n_joints(self) -> int:
        return len(self.width_nm)

    def __call__(self, tau: ArrayLike) -> np.ndarray:
        """Output torque for command ``tau`` (shape ``(n,)`` or ``(..., n)``)."""
        t = _joint_array("tau", tau, self.n_joints)
        return np.sign(t) * np.maximum(np.abs(t) - self._w, 0.0)


def kraft_default_preload(
    torque_limits_nm: ArrayLike,
    threshold_fraction: float = KRAFT_THRESHOLD_FRACTION,
    fractions: ArrayLike = KRAFT_PRELOAD_FRACTIONS,
) -> PreloadFunction:
    """The paper's PLF for the six Kraft joints from their torque limits (command ranges).

    Preload: 10% of the limit on joints 1-3, 5% on joints 4-5 (wrist pitch, yaw), 0 on
    joint 6 (wrist roll, unactuated). Blend half-width: ``threshold_fraction`` of the limit.
    """
    limits = np.array(_per_joint("torque_limits_nm", torque_limits_nm, 6))
    frac = _per_joint("threshold_fraction", threshold_fraction, 1)[0]
    return PreloadFunction(
        preload_nm=tuple(limits * np.array(_per_joint("fractions", fractions, 6))),
        threshold_nm=tuple(limits * frac),
    )


@dataclass(frozen=True)
class JointFriction:
    """Coulomb + stiction + viscous joint friction (Karnopp's model), per joint.

    Sliding (``|qd| > velocity_threshold``): ``tau_f = −coulomb·sign(qd) − viscous·qd``.
    Stuck (``|qd| ≤ velocity_threshold``): friction balances the applied torque up to the
    static limit, ``tau_f = −clip(tau_applied, −static, static)``; a joint breaks away once
    ``|tau_applied| > static``. Usually ``static ≥ coulomb`` (not enforced).
    """

    static_nm: tuple[float, ...]
    coulomb_nm: tuple[float, ...]
    viscous_nm_s_per_rad: tuple[float, ...]
    velocity_threshold_rad_s: tuple[float, ...] | float = 1e-3

    def __post_init__(self) -> None:
        s = _per_joint("static_nm", self.static_nm)
        n = len(s)
        object.__setattr__(self, "static_nm", s)
        object.__setattr__(self, "coulomb_nm", _per_joint("coulomb_nm", self.coulomb_nm, n))
        v = _per_joint("viscous_nm_s_per_rad", self.viscous_nm_s_per_rad, n)
        object.__setattr__(self, "viscous_nm_s_per_rad", v)
        th = _per_joint("velocity_threshold_rad_s", self.velocity_threshold_rad_s, n)
        object.__setattr__(self, "velocity_threshold_rad_s", th)

    @property
    def n_joints(self) -> int:
        return len(self.static_nm)

    def sliding(self, qd_rad_s: ArrayLike) -> np.ndarray:
        """Kinetic friction ``−coulomb·sign(qd) − viscous·qd`` (any velocity)."""
        qd = _joint_array("qd_rad_s", qd_rad_s, self.n_joints)
        return -np.array(self.coulomb_nm) * np.sign(qd) - np.array(self.viscous_nm_s_per_rad) * qd

    def torque(self, qd_rad_s: ArrayLike, tau_applied_nm: ArrayLike) -> np.ndarray:
        """Friction torque acting on the joint (add it to the applied torque)."""
        qd = _joint_array("qd_rad_s", qd_rad_s, self.n_joints)
        tau = _joint_array("tau_applied_nm", tau_applied_nm, self.n_joints)
        static = np.array(self.static_nm)
        stuck = np.abs(qd) <= np.array(self.velocity_threshold_rad_s)
        return np.where(stuck, -np.clip(tau, -static, static), self.sliding(qd))
