"""The safety state machine in isolation: watchdog, fade, clutch, hysteresis, kept mappings
and re-indexing, gain continuity (unit level).

The closed-loop behaviour (real processes, physics) is in the library scenarios
(clutch_reindex, blackout_contact, stall_contact_30ms, ...).
"""

from __future__ import annotations

import itertools

import pytest
from pydantic import ValidationError

from teleop_core.safety.state_machine import SafetyConfig, SafetyMachine
from teleop_core.safety.states import SafetyState as S
from tests.support.safety_legacy import LegacyMachine

CFG = SafetyConfig(stale_ticks=5, fade_ticks=10, ramp_ticks=20, confirm_ticks=50,
                   recover_ticks=3)
TOL = CFG.reindex_tolerance_m
STILL = {"moved_m": 0.0, "moved_eps": 0.0}  # the master's pose did not move


def start(side: str, cfg: SafetyConfig = CFG, peer=S.INIT) -> tuple:
    """A machine and its decisions of the first recover_ticks + 1 fresh ticks."""
    machine = SafetyMachine(side, cfg)
    return machine, [machine.update(0, peer) for _ in range(cfg.recover_ticks + 1)]


def master_engaged(cfg: SafetyConfig = CFG) -> SafetyMachine:
    m, decisions = start("master", cfg)
    d = decisions[-1]
    assert d.state == S.ENGAGED and d.index
    for _ in range(30):
        m.update(0, S.ENGAGED)
    assert m.state == S.ENGAGED and m.update(0, S.ENGAGED).gain_scale == 1.0
    return m


def fade(m: SafetyMachine, ticks: int = 4, **moved):
    """``ticks`` stale ticks from ENGAGED; returns the gains."""
    gains = [m.update(CFG.stale_ticks + 1, S.HOLD, **moved).gain_scale for _ in range(ticks)]
    assert m.state == S.FADE
    return gains


def test_clutch_fades_out_then_reindexes_at_release():
    m = master_engaged()
    d = m.update(0, S.ENGAGED, clutch=True)
    assert (d.state, d.transition) == (S.CLUTCH, "ENGAGED->CLUTCH")
    gains = [m.update(0, S.HOLD, clutch=True, **STILL).gain_scale for _ in range(12)]
    assert gains[0] < 1.0 and all(a >= b for a, b in itertools.pairwise(gains))
    assert gains[-1] == 0.0 and m.state == S.CLUTCH, "held clutch: coupling off, stays"
    d = m.update(0, S.HOLD, clutch=False, **STILL)
    assert d.state == S.ALIGNING and not d.index, "a clutch is never resumed, even still"
    d = m.update(0, S.HOLD, clutch=False)
    assert d.state == S.ENGAGED and d.index, "re-index onto the slave at engagement"
    assert d.gain_scale < 0.1, "and ramp up from zero"


def test_the_first_engagement_waits_for_recover_ticks_fresh_poses_on_both_sides():
    _, decisions = start("master")
    changes = [(k, d.transition) for k, d in enumerate(decisions) if d.transition]
    assert changes == [(CFG.recover_ticks - 1, "INIT->ALIGNING"),
                       (CFG.recover_ticks, "ALIGNING->ENGAGED")]
    _, decisions = start("slave", peer=S.ENGAGED)
    assert [d.state for d in decisions][CFG.recover_ticks - 2:] == [S.INIT, S.ENGAGED, S.ENGAGED]


def test_no_engagement_while_the_clutch_is_held():
    m = SafetyMachine("master", CFG)
    for _ in range(5):
        d = m.update(0, S.INIT, clutch=True)
    assert d.state == S.ALIGNING and d.gain_scale == 0.0


def test_a_stale_slave_during_the_clutch_fades():
    m = master_engaged()
    m.update(0, S.ENGAGED, clutch=True)
    d = m.update(CFG.stale_ticks + 1, S.HOLD, clutch=True)
    assert d.state == S.FADE


def test_the_slave_holds_while_the_master_is_clutched_and_needs_alignment_to_engage():
    s, _ = start("slave", peer=S.ENGAGED)
    assert s.update(0, S.CLUTCH).state == S.HOLD
    assert s.update(0, S.ENGAGED, error_m=0.02).state == S.HOLD, "misaligned: no engagement"
    states = [s.update(0, S.ENGAGED, error_m=0.0).state for _ in range(CFG.recover_ticks - 1)]
    assert states == [S.HOLD] * (CFG.recover_ticks - 2) + [S.ENGAGED], \
        "aligned, after recover_ticks fresh ticks counted from the HOLD"


def test_watchdog_fade_and_ramp_timings():
    m = master_engaged()
    for _ in range(CFG.stale_ticks):
        assert m.update(CFG.stale_ticks, S.ENGAGED).state == S.ENGAGED
    d = m.update(CFG.stale_ticks + 1, S.ENGAGED)
    assert d.state == S.FADE and d.gain_scale == pytest.approx(1.0 - 0.1 ** 2)
    for _ in range(CFG.fade_ticks - 1):
        d = m.update(None, None)
    assert d.gain_scale == 0.0 and m.state == S.FADE, "faded out after fade_ticks"


def test_recovery_waits_for_consecutive_fresh_ticks():
    m = master_engaged()
    fade(m, **STILL)
    stale = CFG.stale_ticks + 1
    for ages in ([0, 0, stale], [0, stale], [0, 0, stale]):  # fresh 2, 1, 2 < 3 ticks
        states = [m.update(a, S.HOLD, **STILL).state for a in ages]
        assert states == [S.FADE] * len(ages), "the master stays in FADE"
    assert [m.update(0, S.HOLD, **STILL).state for _ in range(3)] == [S.FADE, S.FADE, S.ENGAGED]
    s, _ = start("slave", peer=S.ENGAGED)
    assert s.update(stale, S.ENGAGED).state == S.HOLD
    seen = [s.update(a, S.ENGAGED).state for a in (0, 0, stale, 0, 0, 0)]
    assert seen == [S.HOLD] * 5 + [S.ENGAGED], "the slave, likewise"


@pytest.mark.parametrize(("moved", "kept"), [
    ({"moved_m": 0.5 * TOL, "moved_eps": 0.0}, True),
    ({"moved_m": TOL, "moved_eps": CFG.reindex_tolerance_eps}, True),
    ({"moved_m": 1.5 * TOL, "moved_eps": 0.0}, False),
    ({"moved_m": 0.0, "moved_eps": 1.5 * CFG.reindex_tolerance_eps}, False),
    ({}, False),  # motion unknown: re-index, as before
])
def test_the_mapping_is_kept_within_the_tolerance_and_reindexed_beyond(moved, kept):
    m = master_engaged()
    fade(m, **moved)
    decisions = []
    for _ in range(CFG.recover_ticks + 20):  # the slave engages once the master does
        engaged = any(d.state == S.ENGAGED for d in decisions[-1:])
        decisions.append(m.update(0, S.ENGAGED if engaged else S.HOLD, **moved))
    changes = [d.transition for d in decisions if d.transition]
    if kept:
        assert changes == ["FADE->ENGAGED"] and not any(d.index for d in decisions)
    else:
        assert changes == ["FADE->ALIGNING", "ALIGNING->ENGAGED"]
        assert [d.index for d in decisions if d.transition] == [False, True]
        assert decisions[-1].index is False, "followed the slave until it confirmed"
        assert any(d.index for d in decisions[-22:-1] if d.state == S.ENGAGED)


def test_an_indexed_master_follows_the_slave_until_it_confirms_and_a_resumed_one_never():
    m, decisions = start("master")
    follow = [m.update(0, S.HOLD) for _ in range(5)]
    assert decisions[-1].index and all(d.index for d in follow), "re-indexed every tick"
    assert all(d.gain_scale == 0.0 for d in follow), "its ramp waits for the slave's"
    d = m.update(0, S.ENGAGED)
    assert not d.index and d.gain_scale == 1 / CFG.ramp_ticks, "confirmed: mapping stays"
    assert not any(m.update(0, S.ENGAGED).index for _ in range(30))
    fade(m, **STILL)
    resumed = [m.update(0, S.HOLD, **STILL) for _ in range(CFG.recover_ticks + 5)]
    assert [d.transition for d in resumed if d.transition] == ["FADE->ENGAGED"]
    assert not any(d.index for d in resumed), "a kept mapping is never re-indexed"


def test_a_resumed_master_the_slave_does_not_confirm_fades_and_reindexes():
    m = master_engaged()
    fade(m, **STILL)
    decisions = [m.update(0, S.HOLD, **STILL) for _ in range(50)]  # the slave never hears
    changes = [d.transition for d in decisions if d.transition]
    assert changes == ["FADE->ENGAGED", "ENGAGED->FADE", "FADE->ALIGNING", "ALIGNING->ENGAGED"]
    resumed = [d.transition for d in decisions].index("FADE->ENGAGED")
    faded = [d.transition for d in decisions].index("ENGAGED->FADE")
    assert faded - resumed == CFG.stale_ticks + CFG.recover_ticks + 1
    assert decisions[-1].index and decisions[-1].gain_scale == 0.0, "following, no pull"


def test_an_engagement_the_slave_never_confirmed_is_not_resumed():
    m, _ = start("master")  # ENGAGED, but the slave stays in INIT
    fade(m, **STILL)
    changes = [m.update(0, S.HOLD, **STILL).transition for _ in range(CFG.fade_ticks + 5)]
    assert [c for c in changes if c] == ["FADE->ALIGNING", "ALIGNING->ENGAGED"]


def test_gain_is_continuous_through_fade_resume_and_reindex():
    """No jump in gain_scale: each tick moves it by at most one step of the fade (at most
    2/fade_ticks), of the release (1/recover_ticks) or of the ramp (1/ramp_ticks)."""
    cfg = CFG.model_copy(update={"recover_ticks": 10})
    step = max(2.0 / cfg.fade_ticks, 1.0 / cfg.recover_ticks, 1.0 / cfg.ramp_ticks)
    for moved in (STILL, {"moved_m": 2 * TOL, "moved_eps": 0.0}):
        m = master_engaged(cfg)
        gains = [1.0, *fade(m, 8, **moved)]
        resumed_at = None
        for k in range(80):
            d = m.update(0, S.HOLD if k < 10 else S.ENGAGED, **moved)
            gains.append(d.gain_scale)
            if d.transition in ("FADE->ENGAGED", "ALIGNING->ENGAGED"):
                resumed_at = len(gains) - 1
        assert resumed_at is not None and m.state == S.ENGAGED
        assert max(abs(b - a) for a, b in itertools.pairwise(gains)) <= step + 1e-12
        assert gains[-1] == 1.0 and step < 0.25, "the old FADE->ALIGNING dropped ~0.8 at once"
        if moved is STILL:  # the kept mapping: the gain goes on from where it was
            assert gains[resumed_at - 1] < 1.0, "the gain climbs back while the machine waits"
            assert gains[resumed_at] == pytest.approx(gains[resumed_at - 1] + 1 / CFG.ramp_ticks)
            assert gains[4] >= 0.84, "four stale ticks cost little: the fade starts slowly"
        else:  # re-indexed only once the coupling is off
            assert gains[resumed_at - 1] == 0.0


def test_a_cleared_stop_holds_the_slave_before_it_reengages_even_with_the_master_engaged():
    """The master's stop may clear first: it re-indexes and engages while the slave's own
    latch still holds (an estop test saw the slave go ESTOP->ENGAGED->HOLD)."""
    s, _ = start("slave", peer=S.ENGAGED)
    assert s.state == S.ENGAGED
    s.request_estop()
    assert [s.update(0, S.ESTOP).state for _ in range(5)] == [S.ESTOP] * 5
    assert s.update(0, S.ENGAGED).state == S.ESTOP, "latched while the master is engaged"
    s.clear_estop()
    moves = [s.update(0, S.ENGAGED).transition for _ in range(CFG.recover_ticks + 1)]
    assert moves == ["ESTOP->HOLD"] + [None] * (CFG.recover_ticks - 1) + ["HOLD->ENGAGED"]


def test_a_cleared_stop_realigns_the_master_once_the_slave_is_fresh():
    m = master_engaged()
    m.request_estop()
    assert m.update(0, S.ENGAGED).state == S.ESTOP
    m.clear_estop()
    assert m.update(CFG.stale_ticks + 1, S.HOLD).state == S.ESTOP, "stale: stays stopped"
    states = [m.update(0, S.HOLD).state for _ in range(CFG.recover_ticks)]
    assert states == [S.ESTOP] * (CFG.recover_ticks - 1) + [S.ALIGNING]


def test_the_slave_reengages_within_tolerance_of_the_error_it_held():
    tol = CFG.engage_tolerance_m
    s, _ = start("slave", peer=S.ENGAGED)
    assert s.update(CFG.stale_ticks + 1, S.ENGAGED).state == S.HOLD
    pushing = {"error_m": 0.008, "error_eps": 0.0}  # in contact: e is the push, not zero
    far = [s.update(0, S.ENGAGED, **pushing, held_error_m=2 * tol, held_error_eps=0.0).state
           for _ in range(5)]
    assert far == [S.HOLD] * 5, "neither near zero nor near the held error"
    d = s.update(0, S.ENGAGED, **pushing, held_error_m=0.3 * tol, held_error_eps=0.0)
    assert (d.state, d.gain_scale) == (S.ENGAGED, 1.0 / CFG.ramp_ticks), "ramps from 0"
    assert LegacyMachine("slave", CFG).update(0, S.ENGAGED, **pushing) is None, \
        "before: an 8 mm push never re-engaged without a re-index"


def _pair(make, ages, n: int = 1400, still: bool = True):
    """Master and slave joined by pose streams whose age at tick k is ``ages(k)`` (both
    directions); the peer state seen is the peer's state at k − age. ``still``: the
    operator holds the master still and the slave's error is the one it held."""
    m, s = make("master"), make("slave")
    hist = {"master": [S.INIT], "slave": [S.INIT]}
    out = []
    inputs = {"moved_m": 0.0, "moved_eps": 0.0, "held_error_m": 0.0,
              "held_error_eps": 0.0} if still else {}
    for k in range(1, n):
        a = ages(k)
        for side, machine, peer in (("master", m, "slave"), ("slave", s, "master")):
            seen = hist[peer][max(k - 1 - a, 0)]
            change = machine.update(a, seen, **inputs)
            change = getattr(change, "transition", change)
            if change and k > 10:
                out.append((k, side, change))
        for side, machine in (("master", m), ("slave", s)):
            hist[side].append(machine.state)
    return out, m.state, s.state


def _stall_then_bursts(k: int) -> int:
    """Healthy (1 tick), a 35 ms stall from tick 1000, then 90 ticks of bursty delivery
    around the 5-tick watchdog (ages 4, 5, 6: stale one tick in three), then healthy."""
    if 1000 <= k < 1035:
        return k - 999
    if 1035 <= k < 1125:
        return 4 + k % 3
    return 1


def _new(side):
    return SafetyMachine(side, CFG)


def _old(side):
    return LegacyMachine(side, CFG)


def test_the_realtime_cascade_fails_with_the_old_logic_and_not_with_the_new():
    old, _, _ = _pair(_old, _stall_then_bursts)
    fades = [c for c in old if c[2] == "ENGAGED->FADE"]
    assert len(fades) >= 10, f"the old logic cascades: {len(fades)} FADEs"
    assert len([c for c in old if c[2] == "ALIGNING->ENGAGED"]) >= 10, "re-indexing each time"
    new, m, s = _pair(_new, _stall_then_bursts)
    assert [c for _, side, c in new if side == "master"] == ["ENGAGED->FADE", "FADE->ENGAGED"]
    assert [c for _, side, c in new if side == "slave"] == ["ENGAGED->HOLD", "HOLD->ENGAGED"]
    assert (m, s) == (S.ENGAGED, S.ENGAGED)
    moved, _, _ = _pair(_new, _stall_then_bursts, still=False)  # motion unknown: re-index
    assert len([c for c in moved if c[2] == "ENGAGED->FADE"]) == 1


def test_one_late_pose_costs_one_fade_and_one_hold():
    new, m, s = _pair(_new, lambda k: 9 if k == 1000 else 1)
    assert [c for _, _, c in new] == ["ENGAGED->FADE", "ENGAGED->HOLD", "FADE->ENGAGED",
                                      "HOLD->ENGAGED"]
    assert (m, s) == (S.ENGAGED, S.ENGAGED)


@pytest.mark.parametrize(("field", "value", "message"), [
    ("reindex_tolerance_m", 0.006, "reindex_tolerance_m: 0.006 is more than"),
    ("reindex_tolerance_eps", 0.03, "reindex_tolerance_eps"),
    ("reindex_tolerance_m", 0.0, "reindex_tolerance_m"),
    ("recover_ticks", 0, "recover_ticks"),
])
def test_config_bounds_name_the_field(field, value, message):
    with pytest.raises(ValidationError, match=message):
        SafetyConfig(**{field: value})


def test_bad_side_is_rejected():
    with pytest.raises(ValueError, match="side"):
        SafetyMachine("operator")
