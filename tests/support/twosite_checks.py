"""The checks of a two-site deployment, shared by the tests that run one: on three network
namespaces (tests/system/test_netns.py) and in the containers of compose.yaml
(tests/system/test_compose.py).

A *deployment* is any object with ``start() -> Collector`` (routers, the telemetry
collectors of both sites, then the four services), ``stop_router()`` and ``start_router()``
(the central router, the only path between the sites) and ``logs() -> str``. The collectors
reach each site's own router, so telemetry keeps arriving while the central one is stopped.
"""

from __future__ import annotations

import numpy as np

from services.deployment.collect import Collector
from services.local import run_reference
from teleop_core.safety.states import SafetyState
from teleop_records.records import Records
from teleop_records.summary import build_summary

__all__ = ["assert_equals_reference", "assert_outage", "outage"]


def assert_equals_reference(collector: Collector, cfg, reference: Records | None = None
                            ) -> Records:
    """The cell's records are the one-process reference's bit for bit: records,
    transitions, metrics, and no message rejected. Returns the reference."""
    assert collector.complete(), collector.coverage()
    reference = run_reference(cfg).records if reference is None else reference
    records = collector.records()
    assert records.equal(reference) == []
    assert [vars(t) for t in records.transitions] == [vars(t) for t in reference.transitions]
    metrics = build_summary(records, cfg, {})["metrics"]
    assert metrics == build_summary(reference, cfg, {})["metrics"]
    rejected = {name: sum(final["rejected"].values()) for name, final in
                collector.finals.items()}
    assert rejected == {"master-hw": 0, "master": 0, "slave": 0, "slave-hw": 0}, \
        {name: final["rejected"] for name, final in collector.finals.items()}
    return reference


def outage(sites, cfg) -> dict:
    """Cut the sites apart at ~tick 1500, wait for HOLD/FADE, restore, wait for ENGAGED."""
    col = sites.start()
    assert col.wait_progress("slave-hw", 1500, 90), sites.logs()
    cut = min(col.progress.values())
    sites.stop_router()
    assert col.wait_event("slave", "ENGAGED->HOLD", 30), sites.logs()
    assert col.wait_event("master", "ENGAGED->FADE", 30), sites.logs()
    t_fade = col.event_ticks("master", "ENGAGED->FADE")[0]
    assert col.wait_progress("master", t_fade + cfg.safety.fade_ticks + 100, 30)
    sites.start_router()
    assert col.wait_event("slave", "HOLD->ENGAGED", 60), sites.logs()
    assert col.wait_event("master", "ALIGNING->ENGAGED", 60, after=t_fade), sites.logs()
    back = col.event_ticks("slave", "HOLD->ENGAGED")[-1]
    for service in ("master", "slave"):
        assert col.wait_progress(service, back + 400, 60), sites.logs()
    return {"cut": cut, "back": back}


def assert_outage(col: Collector, cfg, ticks: dict) -> None:
    """After :func:`outage`: the slave went to HOLD and the master to FADE, each exactly
    ``stale_ticks + 1`` ticks after its last fresh pose; the master's reflected force faded
    to zero and stayed there, the slave held its position; both re-engaged without a jump
    and were ENGAGED 400 ticks later."""
    stale = cfg.safety.stale_ticks
    rec = col.records()
    holds = col.event_ticks("slave", "ENGAGED->HOLD")
    fades = col.event_ticks("master", "ENGAGED->FADE")
    assert len(holds) == 1 and len(fades) == 1, col.events
    t_hold, t_fade, back = holds[0], fades[0], ticks["back"]
    assert t_hold > ticks["cut"] and t_fade > ticks["cut"]
    # Telemetry of both sites arrived through the outage (the collectors reach each site).
    end = back + 400
    for service in ("master-hw", "master", "slave", "slave-hw"):
        assert col.filled(service, end), service
    # The watchdog, not Zenoh, decided: exactly stale_ticks + 1 without a fresh peer pose.
    assert rec["age_s"][t_hold] == stale + 1 and rec["age_m"][t_fade] == stale + 1
    assert rec["state_s"][t_hold] == SafetyState.HOLD
    gain = rec["gain_m"][t_fade: t_fade + cfg.safety.fade_ticks + 2]
    assert gain[0] < 1.0 and np.all(np.diff(gain) <= 0.0) and gain[-1] == 0.0
    t_align = min(t for t in col.event_ticks("master", "FADE->ALIGNING") if t > t_fade)
    faded = slice(t_fade + cfg.safety.fade_ticks + 1, t_align)
    assert np.abs(rec["tau_m"][faded]).max() < 1e-9, "no reflected force while cut off"
    drift_mm = np.linalg.norm(rec["x_s"][t_hold:back] - rec["x_s"][t_hold], axis=1).max() * 1e3
    assert drift_mm < 5.0, "the slave holds its position"
    # Re-engagement without a jump, and both engaged at the end.
    assert np.linalg.norm(rec["e_s"][back, :3]) * 1e3 <= 1.0
    moves = np.linalg.norm(np.diff(rec["x_s"][back - 5: back + 50], axis=0), axis=1)
    assert moves.max() * 1e3 < 1.0
    assert rec["state_s"][end - 1] == SafetyState.ENGAGED
    assert rec["state_m"][end - 1] == SafetyState.ENGAGED
