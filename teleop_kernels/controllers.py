"""Controllers whose tick is one compiled call (:mod:`teleop_kernels.tick`).

:class:`CompiledMasterController` and :class:`CompiledSlaveController` are the numpy
controllers of teleop_core with ``step`` replaced by the kernel wherever the kernel computes
the same thing: Euler-parameter coupling, with or without the passivity layer, no virtual
walls, no force feedback. Any other configuration runs the numpy ``step`` unchanged, so
every feature keeps working; the kernel is a faster path, never a different law. The
passivity layer's state stays in its :class:`~teleop_core.control.passivity.PassivityLayer`
(the kernel takes and gives it back every tick).
"""

from __future__ import annotations

import numpy as np

from teleop_core.control import MasterController, SlaveController
from teleop_core.control.passivity import PassivityStep
from teleop_core.control.pose import CouplingError, PoseTwist, coupling_error
from teleop_core.control.side import ControlTick
from teleop_kernels import tick as K

__all__ = ["CompiledMasterController", "CompiledSlaveController"]

_ZERO13 = np.zeros(13)
_NO_PASSIVITY = (False, np.zeros(3), np.zeros(10), 0.0)


def _peer_vector(peer: PoseTwist | None) -> tuple[np.ndarray, bool]:
    if peer is None:
        return _ZERO13, False
    return np.concatenate((peer.position_m, peer.eps, peer.linear_m_per_s,
                           peer.angular_rad_per_s)), True  # a new, writable array


class _Compiled:
    """What both compiled controllers share: the model's and the limits' arrays, once."""

    def _setup(self) -> None:
        m = self.model
        self._fixed = np.array(m._fixed, dtype=float)
        self._offsets = np.array(m._offsets, dtype=float)
        self._T_ft = np.array(m.T_flange_tool, dtype=float)
        self._limits = (self._wrench_limit.max_force_n, self._wrench_limit.max_torque_nm,
                        np.array(self._velocity_limit.limit_rad_per_s, dtype=float),
                        float(self._velocity_limit.damping_nm_s_per_rad),
                        np.array(self._actuated, dtype=float),
                        np.array(self._torque_limit.limit_nm, dtype=float))
        self._kp = np.array(self.kp, dtype=float)
        self._kv = np.array(self.kv, dtype=float)
        n = m.dof
        self._out_passivity = K.field_slice("passivity", n)
        self._out_J_eps = K.field_slice("J_eps", n)

    def _mapping_args(self) -> tuple:
        """The mapping as the kernel takes it: writable C float64 copies (a read-only or
        strided array would make numba compile another specialisation)."""
        mp = self.mapping
        return (float(mp.scale), np.array(mp.R_slave_master, dtype=float),
                bool(mp._unrotated), np.array(mp.p_offset_m, dtype=float),
                np.array(mp.R_align, dtype=float))

    def _kernel_applies(self) -> bool:
        return self.zones is None and self.orientation is coupling_error

    def _passivity_args(self, peer_energy_j: float) -> tuple:
        """``(on, state, conf, peer E_in)`` as the kernel takes them (state and conf: fresh
        writable arrays, from the layer)."""
        layer = self.passivity
        if layer is None:
            return _NO_PASSIVITY
        state = np.array([layer.energy_in_j, layer.energy_out_j, layer._peer_in_j])
        conf = np.concatenate(([layer.power_scale, layer.period_s, layer.config.budget_cap_j,
                                layer.config.max_damping_n_s_per_m], layer._weight))
        return True, state, conf, float(peer_energy_j)

    def _passivity_done(self, state: np.ndarray, report: np.ndarray) -> PassivityStep | None:
        """The kernel's layer state back into the layer; its report of this tick."""
        layer = self.passivity
        if layer is None:
            return None
        layer.energy_in_j, layer.energy_out_j, layer._peer_in_j = (float(x) for x in state)
        layer.last = PassivityStep(*(float(x) for x in report))
        return layer.last

    def _tick(self, out: np.ndarray, n: int, coupled: bool,
              passivity_state: np.ndarray) -> ControlTick:
        passivity = self._passivity_done(passivity_state, out[self._out_passivity])
        tau, tau_law, own = out[:n], out[n:2 * n], out[2 * n:2 * n + 13]
        a = 2 * n + 13
        flags = out[a + 28:a + 32]
        err = None
        if flags[K.HAS_ERROR]:
            W = out[a + 12:a + 21].reshape(3, 3)
            err = CouplingError(out[a:a + 6], out[a + 6:a + 12], W, float(out[a + 21]), W, W)
        active = []
        if coupled and flags[K.WRENCH_ACTIVE]:
            active.append("wrench")
        if flags[K.VELOCITY_ACTIVE]:
            active.append("velocity")
        if flags[K.TORQUE_ACTIVE]:
            active.append("torque")
        pose = PoseTwist(own[:3], own[3:7], own[7:10], own[10:13])
        J_eps = out[self._out_J_eps].reshape(6, n) if coupled and self.sign < 0 else None
        return ControlTick(tau, tau_law, pose, err, out[a + 22:a + 28], tuple(active), passivity,
                           J_eps)

    def warm_up(self) -> None:
        """Compile the kernel (or load it from numba's cache: ~1 s, against ~15 s for a
        first compile on the 2-core reference machine) before a loop's first tick."""
        zeros = np.zeros(self.model.dof)
        if isinstance(self, SlaveController):
            self.step(zeros, zeros, None, zeros)
        else:
            self.step(zeros, zeros, None)

    def _checked_q(self, q, qd) -> tuple[np.ndarray, np.ndarray]:
        q = np.asarray(q, dtype=float)
        if q.shape != (self.model.dof,):
            raise ValueError(f"q: expected shape ({self.model.dof},), got {q.shape}")
        # Writable copies: a decoded message's arrays are read-only views, which numba
        # would compile a second specialization for.
        return np.array(q, dtype=float), np.array(qd, dtype=float)


class CompiledMasterController(_Compiled, MasterController):
    """:class:`MasterController` whose default tick is :func:`teleop_kernels.tick.master_tick`."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._setup()
        pre = self.preload
        n = self.model.dof
        self._preload = (pre is not None,
                         np.array(pre._inv_t if pre is not None else np.zeros(n), dtype=float),
                         np.array(pre._p if pre is not None else np.zeros(n), dtype=float))

    def step(self, q, qd, peer: PoseTwist | None, gain_scale: float = 1.0,
             peer_energy_j: float = 0.0, peer_wrench=None) -> ControlTick:
        feedback = self.force_feedback_gain > 0.0 and peer_wrench is not None
        if feedback or not self._kernel_applies():
            return super().step(q, qd, peer, gain_scale, peer_energy_j, peer_wrench)
        q, qd = self._checked_q(q, qd)
        peer_v, has_peer = _peer_vector(peer)
        passivity = self._passivity_args(peer_energy_j)
        out = K.master_tick(q, qd, peer_v, has_peer, float(gain_scale), self._fixed,
                            self._offsets, self._T_ft, *self._mapping_args(), self._kp,
                            self._kv, *self._limits, *self._preload, *passivity)
        return self._tick(out, q.shape[0], has_peer and gain_scale != 0.0, passivity[1])


class CompiledSlaveController(_Compiled, SlaveController):
    """:class:`SlaveController` whose default tick is :func:`teleop_kernels.tick.slave_tick`."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._setup()
        k = self.model.elbow_joint
        has_elbow = k is not None and self.elbow_target_m is not None
        self._elbow = (k if has_elbow else -1,
                       np.array(self.elbow_target_m if has_elbow else np.zeros(3), dtype=float),
                       np.array(self.k_elb, dtype=float) * np.ones(3),
                       float(self.k_damp))

    def step(self, q, qd, peer: PoseTwist | None, tau_grav=None, gain_scale: float = 1.0,
             tau_extra=None, peer_energy_j: float = 0.0) -> ControlTick:
        if tau_grav is None or not self._kernel_applies():
            return super().step(q, qd, peer, tau_grav, gain_scale, tau_extra, peer_energy_j)
        q, qd = self._checked_q(q, qd)
        peer_v, has_peer = _peer_vector(peer)
        extra = np.zeros(q.shape[0]) if tau_extra is None else tau_extra
        passivity = self._passivity_args(peer_energy_j)
        out = K.slave_tick(q, qd, peer_v, has_peer, float(gain_scale), self._fixed,
                           self._offsets, self._T_ft, *self._mapping_args(), self._kp,
                           self._kv, *self._limits, *self._elbow,
                           np.array(tau_grav, dtype=float), np.array(extra, dtype=float),
                           tau_extra is not None, *passivity)
        return self._tick(out, q.shape[0], has_peer and gain_scale != 0.0, passivity[1])
