"""The passivity layer: observer bookkeeping, the controller's guarantee, a delayed two-port.

The closed-loop demonstration (contact with the wall under delay, real physics) is in
tests/sim/test_delay_contact.py and the library's contact_delay_* scenarios.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from teleop_core.control.passivity import PassivityConfig, PassivityLayer

DT = 1e-3


def layer(max_damping=1e12, cap=1e12, scale=1.0, weight=0.01) -> PassivityLayer:
    cfg = PassivityConfig(enabled=True, max_damping_n_s_per_m=max_damping, budget_cap_j=cap)
    return PassivityLayer(cfg, DT, scale, weight)


def test_no_excess_leaves_the_force_unchanged_and_counts_both_directions():
    pc = layer()
    pc.observe_peer(1.0)
    f, nu = np.array([1.0, 0, 0, 0, 0, 0]), np.array([-2.0, 0, 0, 0, 0, 0])
    out = pc.apply(f, nu)  # p = -f·nu = +2 W into the channel
    assert out is f and pc.energy_in_j == pytest.approx(2e-3) and pc.energy_out_j == 0.0
    out = pc.apply(f, -nu)  # 2 W out of the channel, within the 1 J budget
    assert out is f and pc.energy_out_j == pytest.approx(2e-3)
    assert pc.last.damping == 0.0 and pc.last.margin_j == pytest.approx(1.0 - 2e-3)


def test_excess_is_dissipated_exactly_by_a_damper_opposing_the_motion():
    pc = layer()
    pc.observe_peer(1e-3)
    f, nu = np.array([10.0, 0, 0, 0, 0, 0]), np.array([1.0, 0, 0, 0.5, 0, 0])
    out = pc.apply(f, nu)  # wants 10 mJ out, 1 mJ available
    assert pc.energy_out_j == pytest.approx(1e-3, abs=1e-15)
    assert pc.last.dissipated_j == pytest.approx(9e-3)
    dv = out - f
    assert dv @ nu < 0.0, "the correction opposes the motion"
    assert dv[3] == pytest.approx(0.01 * 0.5 * dv[0] / 1.0), "rotation weighted by c"


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.tuples(st.floats(-50, 50), st.floats(-2, 2), st.floats(0, 0.02)),
             min_size=1, max_size=80),
    st.sampled_from([1.0, 4.0]),
)
def test_output_never_exceeds_what_the_peer_put_in(steps, scale):
    """Uncapped, the controller enforces E_out(k) <= E_in,peer(k) at every tick."""
    pc = layer(scale=scale)
    peer = 0.0
    for force, vel, d_peer in steps:
        peer += d_peer
        pc.observe_peer(peer)
        pc.apply(np.array([force, 0, 0, 0, 0, 0.0]), np.array([vel, 0, 0, 0, 0, 0.0]))
        assert pc.energy_out_j <= peer + 1e-12
        assert pc.energy_in_j >= 0.0 and pc.last.damping >= 0.0


def test_the_damping_cap_and_the_budget_cap():
    pc = layer(max_damping=5.0)
    pc.observe_peer(0.0)
    out = pc.apply(np.array([10.0, 0, 0, 0, 0, 0]), np.array([1.0, 0, 0, 0, 0, 0]))
    assert pc.last.damping == 5.0 and out[0] == pytest.approx(5.0)
    assert pc.last.margin_j < 0.0, "a capped controller leaves a deficit, visible"
    capped = layer(cap=0.01)
    capped.observe_peer(1.0)  # a large surplus
    assert capped.apply(np.zeros(6), np.zeros(6)) is not None
    assert capped.last.margin_j == pytest.approx(0.01), "surplus beyond the cap forgotten"


def test_a_peer_restart_rebases_the_budget():
    pc = layer()
    pc.observe_peer(2.0)
    pc.apply(np.array([1.0, 0, 0, 0, 0, 0]), np.array([500.0, 0, 0, 0, 0, 0]))  # 0.5 J out
    pc.observe_peer(0.1)  # the peer restarted from zero
    assert pc.last.margin_j == pytest.approx(1.5)
    pc.apply(np.zeros(6), np.zeros(6))
    assert pc.last.margin_j == pytest.approx(0.0), "no stale budget after a restart"


def test_bad_construction_names_the_argument():
    with pytest.raises(ValueError, match="period_s"):
        PassivityLayer(PassivityConfig(), 0.0, 1.0, 0.1)
    with pytest.raises(ValueError, match="power_scale"):
        PassivityLayer(PassivityConfig(), DT, float("nan"), 0.1)


def _two_masses(delay: int, passivity: bool, ticks: int = 4000) -> np.ndarray:
    """Two free masses coupled by the position-position law (spring k, damper b on the
    velocity difference) through a ``delay``-tick channel each way, released from an offset
    of 1 cm; returns the stored energy (kinetic + the spring's on the true offset)."""
    m_m, m_s, k, b = 1.0, 2.0, 2000.0, 2.0
    pcs = (layer(max_damping=1e4), layer(max_damping=1e4))
    x, v = np.array([0.01, 0.0]), np.zeros(2)
    hist = [(0.01, 0.0, 0.0, 0.0, 0.0, 0.0)] * (delay + 1)  # x_m, v_m, x_s, v_s, E_m, E_s
    energy = np.empty(ticks)
    for t in range(ticks):
        xm_d, vm_d, xs_d, vs_d, em_d, es_d = hist[-1 - delay]
        f_m = k * (xs_d - x[0]) + b * (vs_d - v[0])
        f_s = k * (xm_d - x[1]) + b * (vm_d - v[1])
        if passivity:
            pcs[0].observe_peer(es_d)
            pcs[1].observe_peer(em_d)
            f_m = pcs[0].apply(np.r_[f_m, np.zeros(5)], np.r_[v[0], np.zeros(5)])[0]
            f_s = pcs[1].apply(np.r_[f_s, np.zeros(5)], np.r_[v[1], np.zeros(5)])[0]
        v += DT * np.array([f_m / m_m, f_s / m_s])
        x += DT * v
        hist.append((x[0], v[0], x[1], v[1], pcs[0].energy_in_j, pcs[1].energy_in_j))
        energy[t] = 0.5 * (m_m * v[0] ** 2 + m_s * v[1] ** 2 + k * (x[0] - x[1]) ** 2)
    return energy


def test_a_delayed_position_position_coupling_is_unstable_and_the_layer_stabilises_it():
    e0 = 0.5 * 2000.0 * 0.01**2
    free = _two_masses(20, passivity=False)
    damped = _two_masses(20, passivity=True)
    assert free[-500:].max() > 10.0 * e0, "the delayed coupling generates energy"
    assert damped.max() <= e0 * (1 + 1e-6), "with the layer it never exceeds the initial energy"
