"""One controller tick as one compiled call: the kinematics, the coupling law of eq. (36a)
or (36b) (+ τ_red of eq. 28 on the slave, + the preload function of Fig. 4 on the master),
then the limits in the order of :class:`teleop_core.control.side.SideController`: the
Cartesian wrench limit before the Jacobian transpose, the velocity limit's braking torque,
the torque limit last (a non-finite torque becomes a zero command).

The numpy path (``MasterController.step`` / ``SlaveController.step``) is the readable
reference; these kernels compute the same quantities for its default configuration (Euler
parameters, with or without the passivity layer, no virtual walls, no force feedback) and
agree with it to
round-off (tests/core/test_kernels.py). Each part names the numpy function it mirrors (the order
of the tick: docs/equations.md, *The tick*):

- :func:`_own_state`: ``SideController.own_state``;
- ``teleop_kernels.kinematics.coupling_error``: ``teleop_core.control.pose.coupling_error``;
- :func:`_law`: ``teleop_core.control.laws.cartesian_wrench``, ``control.steps.scale_wrench``,
  ``safety.limits.WrenchLimit.apply``, the passivity layer if on (:func:`_passivity`:
  ``control.steps.passivity_step``), then ``control.laws.master_torque`` /
  ``slave_torque`` (the force feedback step is not compiled);
- the preload loop of :func:`master_tick`: ``friction.PreloadFunction.apply_unchecked``;
- the τ_red loop of :func:`slave_tick`: ``control.laws.redundancy_torque`` with
  ``kinematics.chain.elbow_jacobian`` (``SlaveController.redundancy``);
- :func:`_finish`: ``SideController._finish`` (``safety.limits.VelocityLimit.apply``, the
  actuation mask, ``safety.limits.TorqueLimit.apply``).

Output layout (:data:`OUT_FIELDS`): one fresh float64 array per call, sliced by the caller.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from teleop_kernels.kinematics import JIT, coupling_error, fk_jacobian, map_state

__all__ = ["OUT_FIELDS", "field_slice", "master_tick", "out_size", "passivity_idle",
           "slave_tick"]

#: (name, length) of the output array, in order; ``n`` is the arm's dof.
OUT_FIELDS = (("tau", "n"), ("tau_law", "n"), ("own", 13), ("e", 6), ("e_dot", 6), ("W", 9),
              ("delta_eps4", 1), ("wrench", 6), ("flags", 4), ("passivity", 5))
#: flags: has an error (a peer pose was given), wrench / velocity / torque limit active.
HAS_ERROR, WRENCH_ACTIVE, VELOCITY_ACTIVE, TORQUE_ACTIVE = range(4)


def field_slice(name: str, n: int) -> slice:
    """Where field ``name`` of :data:`OUT_FIELDS` is in the output of an ``n``-joint arm
    (``"J_eps"``: the J_ε block after them)."""
    start = 0
    for field, size in OUT_FIELDS:
        length = n if size == "n" else size
        if field == name:
            return slice(start, start + length)
        start += length
    if name == "J_eps":
        return slice(start, start + 6 * n)
    raise KeyError(name)


def out_size(n: int) -> int:
    """The output's length: the fields of :data:`OUT_FIELDS`, then J_ε (6 × n, row-major;
    the slave's, when the coupling acted)."""
    return sum(n if size == "n" else size for _, size in OUT_FIELDS) + 6 * n


@njit(**JIT)
def _passivity_apply(force, nu, state, conf, report):
    """``PassivityLayer.apply`` on ``force`` (6,), in place. ``state`` = ``[E_in, E_out,
    E_in,peer]`` (J, updated), ``conf`` = ``[λ, Δt, budget cap, max damping, D (6)]``;
    ``report`` gets the layer's ``PassivityStep`` (E_in, E_out, margin, β, dissipated)."""
    lam, dt, cap, max_d = conf[0], conf[1], conf[2], conf[3]
    floor = state[2] - cap
    if state[1] < floor:
        state[1] = floor
    fv = 0.0
    for r in range(6):
        fv += force[r] * nu[r]
    p = -lam * fv  # power into the channel at this port (scaled)
    damping = dissipated = 0.0
    excess = state[1] + max(-p, 0.0) * dt - state[2]
    if excess > 0.0:
        nu_d = 0.0
        for r in range(6):
            nu_d += nu[r] * (conf[4 + r] * nu[r])
        if nu_d > 0.0:
            damping = min(excess / (lam * nu_d * dt), max_d / lam)
            for r in range(6):
                force[r] = force[r] - damping * (conf[4 + r] * nu[r])
            dissipated = lam * damping * nu_d * dt
            p += lam * damping * nu_d
    if p >= 0.0:
        state[0] += p * dt
    else:
        state[1] -= p * dt
    report[0], report[1], report[2] = state[0], state[1], state[2] - state[1]
    report[3], report[4] = damping, dissipated


@njit(**JIT)
def _passivity(wrench, sign, own, W, state, conf, peer_energy, report):
    """``teleop_core.control.steps.passivity_step``: the port's velocity ``ν = [v; W ω]``,
    the peer's ``E_in`` taken first (a decrease re-bases: ``observe_peer``), then the
    damper on the force on the arm ``σ w`` (``wrench`` updated in place)."""
    if peer_energy < state[2]:
        state[1] = peer_energy
    state[2] = peer_energy
    nu = np.empty(6)
    for r in range(3):
        nu[r] = own[7 + r]
        nu[3 + r] = W[r, 0] * own[10] + W[r, 1] * own[11] + W[r, 2] * own[12]
    force = np.empty(6)
    for r in range(6):
        force[r] = sign * wrench[r]
    _passivity_apply(force, nu, state, conf, report)
    for r in range(6):
        wrench[r] = sign * force[r]


@njit(**JIT)
def passivity_idle(state, conf, report):
    """``PassivityLayer.idle``: a tick without coupling (no power at the port)."""
    zero = np.zeros(6)
    _passivity_apply(zero, zero, state, conf, report)


@njit(**JIT)
def _law(J, e, e_dot, W, kp, kv, gain_scale, max_f, max_m, sign, wrench, tau, own,
         passivity, pstate, pconf, peer_energy, preport):
    """``τ = ±J_εᵀ (K_p e + K_v ė)`` of eq. (36a/b), ``J_εᵀ w = J_fᵀ [w_v; Wᵀ w_o]``, with the
    wrench limit (force and δε̂ parts scaled to their norms) on ``gain_scale · w`` and then,
    if ``passivity``, the passivity layer. Returns whether the wrench limit was active.

    Mirrors, in order: ``teleop_core.control.laws.cartesian_wrench`` (``w = K_p e + K_v ė``),
    ``teleop_core.control.steps.scale_wrench`` (``gain_scale · w``),
    ``teleop_core.safety.limits.WrenchLimit.apply``, ``control.steps.passivity_step``, then
    ``teleop_core.control.laws.master_torque`` (``sign = +1``) or ``slave_torque``
    (``sign = −1``; the caller adds ``τ_other``)."""
    for r in range(6):
        w = kp[r] * e[r] + kv[r] * e_dot[r]
        wrench[r] = gain_scale * w if gain_scale != 1.0 else w
    f = math.sqrt(wrench[0] * wrench[0] + wrench[1] * wrench[1] + wrench[2] * wrench[2])
    m = math.sqrt(wrench[3] * wrench[3] + wrench[4] * wrench[4] + wrench[5] * wrench[5])
    active = not (f <= max_f and m <= max_m)
    if active:
        if f > max_f:
            for r in range(3):
                wrench[r] *= max_f / f
        if m > max_m:
            for r in range(3, 6):
                wrench[r] *= max_m / m
    if passivity:
        _passivity(wrench, sign, own, W, pstate, pconf, peer_energy, preport)
    g = np.empty(6)
    for r in range(3):
        g[r] = wrench[r]
        g[r + 3] = W[0, r] * wrench[3] + W[1, r] * wrench[4] + W[2, r] * wrench[5]
    n = J.shape[1]
    for i in range(n):
        acc = 0.0
        for r in range(6):
            acc += J[r, i] * g[r]
        tau[i] = -acc if sign < 0.0 else acc
    return active


@njit(**JIT)
def _finish(tau_law, qd, v_max, damping, actuated, limit, out_tau, flags):
    """The velocity limit (``τ −= d (q̇ − clip(q̇, ±v))``), the actuation mask, the torque
    limit (clip to ±limit; non-finite → zeros): ``SideController._finish``, i.e.
    ``teleop_core.safety.limits.VelocityLimit.apply`` then ``TorqueLimit.apply``."""
    n = tau_law.shape[0]
    fast = True
    for i in range(n):
        if not abs(qd[i]) <= v_max[i]:
            fast = False
    v_active = False
    for i in range(n):
        out_tau[i] = tau_law[i]
    if not fast:
        for i in range(n):
            excess = qd[i] - min(max(qd[i], -v_max[i]), v_max[i])
            if excess != 0.0:
                v_active = True
        if v_active:
            for i in range(n):
                out_tau[i] = tau_law[i] - damping * (qd[i] - min(max(qd[i], -v_max[i]), v_max[i]))
    for i in range(n):
        out_tau[i] = out_tau[i] * actuated[i]
    within, finite = True, True
    for i in range(n):
        if not abs(out_tau[i]) <= limit[i]:
            within = False
        if not math.isfinite(out_tau[i]):
            finite = False
    t_active = False
    if not within:
        if not finite:
            for i in range(n):
                out_tau[i] = 0.0
            t_active = True
        else:
            for i in range(n):
                clipped = min(max(out_tau[i], -limit[i]), limit[i])
                if clipped != out_tau[i]:
                    t_active = True
                out_tau[i] = clipped
    flags[VELOCITY_ACTIVE] = 1.0 if v_active else 0.0
    flags[TORQUE_ACTIVE] = 1.0 if t_active else 0.0


@njit(**JIT)
def _views(out, n):
    a = 2 * n
    return (out[:n], out[n:a], out[a:a + 13], out[a + 13:a + 19], out[a + 19:a + 25],
            out[a + 25:a + 34].reshape((3, 3)), out[a + 34:a + 35], out[a + 35:a + 41],
            out[a + 41:a + 45], out[a + 45:a + 50])


@njit(**JIT)
def _own_state(q, qd, fixed, offsets, T_flange_tool, scale, R_map, unrotated, p_offset,
               R_align, own):
    """FK and Jacobian (eq. 37), then the mapping: writes the tool's pose and twist in the
    common frame into ``own`` (13,); returns the joint frames and the mapped Jacobian.
    ``SideController.own_state`` (``ChainModel.compute_unchecked``, then
    ``WorkspaceMapping.map_state``)."""
    n = q.shape[0]
    frames = np.empty((n, 4, 4))
    T_tool = np.empty((4, 4))
    J_base = np.empty((6, n))
    J = np.empty((6, n))
    fk_jacobian(q, fixed, offsets, T_flange_tool, frames, T_tool, J_base)
    map_state(T_tool, J_base, qd, scale, R_map, unrotated, p_offset, R_align, J, own)
    return frames, J


@njit(**JIT)
def master_tick(q, qd, peer, has_peer, gain_scale, fixed, offsets, T_flange_tool,
                scale, R_map, unrotated, p_offset, R_align, kp, kv, max_f, max_m,
                v_max, damping, actuated, limit, preload, preload_inv_t, preload_p,
                passivity, pstate, pconf, peer_energy):
    """:meth:`teleop_core.control.MasterController.step` (eq. 36a, then the preload
    function of Fig. 4: ``τ + p · clip(τ / t, −1, 1)``, i.e.
    ``teleop_core.friction.PreloadFunction.apply_unchecked``, then the limits). ``peer`` is
    the slave's pose ``[x, ε, v, ω]`` (13,) in the common frame; ``passivity``: the layer
    is on, its state ``pstate`` (updated) and ``pconf`` as :func:`_passivity_apply` takes
    them, ``peer_energy`` the slave's ``E_in``."""
    n = q.shape[0]
    out = np.zeros(8 * n + 50)
    tau, tau_law, own, e, e_dot, W, d4, wrench, flags, preport = _views(out, n)
    _frames, J = _own_state(q, qd, fixed, offsets, T_flange_tool, scale, R_map, unrotated,
                           p_offset, R_align, own)
    if has_peer:
        d4[0] = coupling_error(own, peer, e, e_dot, W)
        flags[HAS_ERROR] = 1.0
    if has_peer and gain_scale != 0.0:
        if _law(J, e, e_dot, W, kp, kv, gain_scale, max_f, max_m, 1.0, wrench, tau_law, own,
                passivity, pstate, pconf, peer_energy, preport):
            flags[WRENCH_ACTIVE] = 1.0
        if preload:
            for i in range(n):
                tau_law[i] = tau_law[i] + preload_p[i] * min(max(tau_law[i] * preload_inv_t[i],
                                                                 -1.0), 1.0)
    elif passivity:
        passivity_idle(pstate, pconf, preport)
    _finish(tau_law, qd, v_max, damping, actuated, limit, tau, flags)
    return out


@njit(**JIT)
def slave_tick(q, qd, peer, has_peer, gain_scale, fixed, offsets, T_flange_tool,
               scale, R_map, unrotated, p_offset, R_align, kp, kv, max_f, max_m,
               v_max, damping, actuated, limit, elbow, elbow_target, k_elb, k_damp,
               tau_grav, tau_extra, has_extra, passivity, pstate, pconf, peer_energy):
    """:meth:`teleop_core.control.SlaveController.step`: ``τ_grav + τ_red + τ_extra +
    gain_scale · τ_coupling`` (eqs. 36b, 28), then the limits. ``peer`` is the mapped
    master pose (13,); ``elbow`` the elbow joint's index (−1: none, τ_red is the damping
    ``−k_damp q̇`` alone). τ_red mirrors ``SlaveController.redundancy``
    (``teleop_core.control.laws.redundancy_torque`` with
    ``teleop_core.kinematics.chain.elbow_jacobian``); the coupling mirrors
    ``teleop_core.control.laws.slave_torque(J, W, w, τ_other)``."""
    n = q.shape[0]
    out = np.zeros(8 * n + 50)
    tau, tau_law, own, e, e_dot, W, d4, wrench, flags, preport = _views(out, n)
    frames, J = _own_state(q, qd, fixed, offsets, T_flange_tool, scale, R_map, unrotated,
                           p_offset, R_align, own)
    for i in range(n):  # τ_red = J_elbᵀ K_elb (x_elb,des − x_elb) − k_damp q̇ (eq. 28)
        tau_law[i] = -k_damp * qd[i]
    if elbow >= 0:
        pk = frames[elbow, :3, 3]
        f = np.empty(3)
        for r in range(3):
            f[r] = k_elb[r] * (elbow_target[r] - pk[r])
        for i in range(elbow + 1):
            z = frames[i, :3, 2]
            dx = pk[0] - frames[i, 0, 3]
            dy = pk[1] - frames[i, 1, 3]
            dz = pk[2] - frames[i, 2, 3]
            jx, jy, jz = z[1] * dz - z[2] * dy, z[2] * dx - z[0] * dz, z[0] * dy - z[1] * dx
            tau_law[i] = (jx * f[0] + jy * f[1] + jz * f[2]) - k_damp * qd[i]
        for i in range(elbow + 1, n):  # the zero columns of J_elb (0 · NaN is NaN, as in numpy)
            tau_law[i] = (0.0 * f[0] + 0.0 * f[1] + 0.0 * f[2]) - k_damp * qd[i]
    for i in range(n):
        tau_law[i] = tau_law[i] + tau_grav[i]
    if has_extra:
        for i in range(n):
            tau_law[i] = tau_law[i] + tau_extra[i]
    if has_peer:
        d4[0] = coupling_error(peer, own, e, e_dot, W)
        flags[HAS_ERROR] = 1.0
    if has_peer and gain_scale != 0.0:
        tau_c = np.empty(n)
        if _law(J, e, e_dot, W, kp, kv, gain_scale, max_f, max_m, -1.0, wrench, tau_c, own,
                passivity, pstate, pconf, peer_energy, preport):
            flags[WRENCH_ACTIVE] = 1.0
        for i in range(n):
            tau_law[i] = tau_law[i] + tau_c[i]
        J_eps = out[2 * n + 50:].reshape((6, n))  # diag(I, W) J, as the numpy slave's
        for r in range(3):
            for i in range(n):
                J_eps[r, i] = J[r, i]
                J_eps[r + 3, i] = W[r, 0] * J[3, i] + W[r, 1] * J[4, i] + W[r, 2] * J[5, i]
    elif passivity:
        passivity_idle(pstate, pconf, preport)
    _finish(tau_law, qd, v_max, damping, actuated, limit, tau, flags)
    return out
