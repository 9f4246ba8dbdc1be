"""Two sites and a router on three "hosts" of one machine (Linux network namespaces).

Layout (services.deploy.twosites): the operator host runs master-hw and master, the remote
host slave and slave-hw, each site's services being clients of their site's router; the
router host runs the central router, the only path between the sites (no host forwards IP),
and the telemetry collectors. Addresses are 10.213.x.y inside the namespaces only.

* lockstep over the three hosts reproduces the loopback reference bit for bit;
* stopping the central router sends the slave to HOLD and the master to FADE (seen in their
  telemetry, which keeps arriving from each site), and both re-engage, without a jump, when
  it comes back — the same processes throughout.

Skipped, with the reason, when namespaces cannot be made here (not root, no iproute2); under
CI (``CI`` set) that fails instead (tests/conftest.py, ``requires_system``).
"""

from __future__ import annotations

import signal
import subprocess
import uuid

import numpy as np
import pytest

from services.config import load_config
from services.deploy.launch import wait_all
from services.deploy.netns import Hosts, netns_unavailable
from services.deploy.topology import LOCKSTEP_OVERRIDES
from services.deploy.twosites import TwoSites
from services.local import run_reference
from services.summary import build_summary
from teleop_core.messages import SafetyState

_REASON = netns_unavailable()
# never silently under CI (root, iproute2 from .ci/run): there it fails (tests/conftest.py)
pytestmark = [pytest.mark.timeout(180), pytest.mark.requires_system(
    None if _REASON is None else f"network namespaces are needed for the multi-host "
                                 f"tests: {_REASON}")]


def config(**overrides):
    return load_config(overrides={"transport.prefix": f"test-{uuid.uuid4().hex[:10]}",
                                  "transport.json5_overrides": LOCKSTEP_OVERRIDES,
                                  **overrides})


def test_lockstep_across_three_hosts_equals_the_loopback_reference(tmp_path):
    cfg = config(**{"run.max_ticks": 1500})
    with Hosts() as hosts:
        sites = TwoSites(hosts, cfg, tmp_path)
        try:
            collector = sites.start()
            finished = wait_all(sites.services(), timeout=120)
        finally:
            codes = sites.close()
        assert finished, sites.logs()
    assert all(code == 0 for code in codes.values()), f"{codes}\n{sites.logs()}"
    assert collector.complete()
    reference = run_reference(cfg).records
    records = collector.records()
    assert records.equal(reference) == []
    assert [vars(t) for t in records.transitions] == [vars(t) for t in reference.transitions]
    metrics = build_summary(records, cfg, {})["metrics"]
    assert metrics == build_summary(reference, cfg, {})["metrics"]
    rejected = {name: sum(final["rejected"].values()) for name, final in
                collector.finals.items()}
    assert rejected == {"master-hw": 0, "master": 0, "slave": 0, "slave-hw": 0}


def _outage(sites: TwoSites, cfg) -> dict:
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


def test_router_outage_sends_both_sides_safe_and_they_reengage(tmp_path):
    cfg = config(**{"run.scenario": "free_space", "run.max_ticks": 60000})
    stale = cfg.safety.stale_ticks
    with Hosts() as hosts:
        sites = TwoSites(hosts, cfg, tmp_path)
        try:
            ticks = _outage(sites, cfg)
        finally:
            codes = sites.close()
    # Stopped cleanly (SIGTERM), never restarted.
    assert all(code == 0 for code in codes.values()), f"{codes}\n{sites.logs()}"
    col = sites.collector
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


def test_hosts_and_their_processes_are_removed_even_when_a_run_fails():
    with pytest.raises(RuntimeError, match="boom"), Hosts() as hosts:
        a, b = hosts.add("fa"), hosts.add("fb")
        addr_a, addr_b = hosts.link(a, b)
        assert (addr_a, addr_b) == ("10.213.1.1", "10.213.1.2")
        sleeper = subprocess.Popen([*hosts.exec_prefix(b), "sh", "-c", "echo up; exec sleep 60"],
                                   stdout=subprocess.PIPE, text=True)
        assert sleeper.stdout.readline() == "up\n"  # running on host b now
        assert sleeper.pid in hosts.pids(b)
        raise RuntimeError("boom")
    assert sleeper.wait(timeout=10) == -signal.SIGKILL
    listed = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout
    assert hosts.tag not in listed

