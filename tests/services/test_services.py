"""The four services as real OS processes over real Zenoh sessions on loopback (lockstep).

Each test gets its own key prefix and free ports, with multicast scouting off, so that two
runs never see each other.
"""

from __future__ import annotations

import signal
import threading

import numpy as np
import pytest

from services.local import run_reference
from services.orchestrator import run_cell
from teleop_core.safety.states import SafetyState
from tests.support.configs import cell_config

pytestmark = pytest.mark.timeout(240)


def wait_progress(run, service: str, tick: int, timeout: float = 60.0) -> None:
    if not run.wait_progress(service, tick, timeout):
        raise TimeoutError(f"{service} did not reach tick {tick}")


def transitions(records, side: str) -> list[tuple[int, str]]:
    return [(t.tick, t.change) for t in records.transitions if t.side == side]


@pytest.mark.parametrize("pose_period", [1, 4])
@pytest.mark.slow
def test_networked_lockstep_reproduces_the_reference_bit_for_bit(pose_period):
    """Also with the split-rate coupling (a pose every 4 ticks): the controllers wait for
    the peer's poses of its send ticks only, and the reference holds them the same way."""
    config = cell_config(**{"run.max_ticks": 1500, "run.pose_period_ticks": pose_period})
    run = run_cell(config)
    assert run.ok, run.exit_codes
    reference = run_reference(config).records
    assert run.records.equal(reference) == []
    assert [vars(t) for t in run.records.transitions] == [
        vars(t) for t in reference.transitions
    ]
    assert all(final["rejected"] == {} or not any(final["rejected"].values())
               for final in run.finals.values())
    engaged = run.records.arrays["state_s"][200:] == SafetyState.ENGAGED
    ages = run.records.arrays["age_s"][200:][engaged]  # d = 1, plus the hold
    assert sorted(set(ages.tolist())) == list(range(1, pose_period + 1))


def _kill_at(service: str, tick: int, then=None):
    def control(procs, run):
        wait_progress(run, "slave-hw", tick)
        procs[service].send_signal(signal.SIGKILL)
        if then is not None:
            then(procs, run)

    return control


@pytest.mark.slow
def test_killing_the_master_sends_the_slave_to_hold_within_stale_ticks():
    config = cell_config(**{"run.motion": "free_space", "run.max_ticks": 3500})
    run = run_cell(config, control=_kill_at("master", 1500))
    assert run.exit_codes["master"] == -signal.SIGKILL
    rec = run.records
    holds = [t for t, c in transitions(rec, "slave") if c == "ENGAGED->HOLD"]
    assert len(holds) == 1
    t_hold = holds[0]
    assert rec["age_s"][t_hold] == config.safety.stale_ticks + 1
    assert rec["state_s"][-1] == SafetyState.HOLD
    drift = np.linalg.norm(rec["x_s"][-1] - rec["x_s"][t_hold]) * 1000.0
    assert drift < 5.0, "the slave holds its position"


@pytest.mark.slow
def test_killing_the_slave_makes_the_master_fade():
    config = cell_config(**{"run.motion": "free_space", "run.max_ticks": 3500})
    run = run_cell(config, control=_kill_at("slave", 1500))
    rec = run.records
    fades = [t for t, c in transitions(rec, "master") if c == "ENGAGED->FADE"]
    assert len(fades) == 1
    t_fade = fades[0]
    assert rec["age_m"][t_fade] == config.safety.stale_ticks + 1
    g = rec["gain_m"][t_fade: t_fade + config.safety.fade_ticks + 2]
    assert g[0] < 1.0 and np.all(np.diff(g) <= 0.0) and g[-1] == 0.0
    after = t_fade + config.safety.fade_ticks + 1
    assert np.abs(rec["tau_m"][after:]).max() < 1e-9, "no reflected force after the fade"


@pytest.mark.slow
def test_restarted_master_rejoins_and_the_pair_reengages_without_a_jump():
    config = cell_config(**{"run.motion": "free_space", "run.max_ticks": 7000})
    restarted = threading.Event()

    def restart(procs, run):
        wait_progress(run, "slave-hw", 2200)  # the slave has been holding for a while
        run.spawn("master")
        restarted.set()

    run = run_cell(config, control=_kill_at("master", 1500, then=restart))
    assert restarted.is_set()
    rec = run.records
    slave = transitions(rec, "slave")
    assert [c for _, c in slave] == ["INIT->ENGAGED", "ENGAGED->HOLD", "HOLD->ENGAGED"]
    t_engage = slave[-1][0]
    step_mm = np.linalg.norm(rec["e_s"][t_engage, :3]) * 1000.0
    assert step_mm <= 1.0, "re-indexed: the slave does not jump at re-engagement"
    moves = np.linalg.norm(np.diff(rec["x_s"][t_engage - 5: t_engage + 50], axis=0), axis=1)
    assert moves.max() * 1000.0 < 1.0
    assert rec["state_s"][-1] == SafetyState.ENGAGED
    assert rec["state_m"][-1] == SafetyState.ENGAGED
