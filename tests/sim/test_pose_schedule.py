"""The split-rate schedule of the cross-site poses (services.nodes.pose_schedule)."""

from __future__ import annotations

import pytest

from services.nodes.pose_schedule import PoseSchedule


@pytest.mark.parametrize("period", [1, 2, 4, 7])
def test_newest_sent_is_the_last_due_tick(period):
    s = PoseSchedule(period)
    for tick in range(50):
        sent = s.newest_sent(tick)
        assert s.due(sent) and sent <= tick < sent + period
        assert all(not s.due(k) for k in range(sent + 1, tick + 1))
    assert s.hold_ticks == period - 1


def test_a_period_below_one_is_refused():
    with pytest.raises(ValueError, match="pose_period_ticks"):
        PoseSchedule(0)


def test_the_reference_holds_each_pose_for_one_period():
    """In the one-process reference a pose every 4 ticks is used 1..4 ticks old (d = 1),
    and the demo's first two seconds stay within their bounds."""
    import numpy as np

    from services.local import run_reference
    from teleop_config.cell import load_config
    from teleop_core.safety.states import SafetyState

    cfg = load_config(None, {"run": {"pose_period_ticks": 4, "max_ticks": 2000}}, environ={})
    rec = run_reference(cfg).records
    a = rec.arrays
    engaged = a["state_s"][100:] == SafetyState.ENGAGED
    assert engaged.all()
    assert np.bincount(a["age_s"][100:]).tolist()[1:] == [475] * 4
    assert [t.change for t in rec.transitions if t.side == "slave"] == ["INIT->ENGAGED"]
