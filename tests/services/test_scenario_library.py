"""Every library scenario in lockstep (``teleop scenario run``), and the reproducibility of
impaired lockstep runs.

A scenario of network impairments runs in this process (``--in-process``: the one-process
loop with the same fault channels), one with process faults or e-stop presses with the
service processes; that the two give the same records and counts is checked here on an
impaired run of every channel kind and on a library scenario of each fault family.

Each scenario's assertions were chosen to hold for the current controller; properties it
misses are marked ``known_failure`` in the file (XFAIL; an XPASS fails the run).
"""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from services.local import run_reference
from services.scenario import Scenario, library_names, load_scenario, run_scenario
from services.scenario.cli import scenario_app
from services.scenario.in_process import in_process_refusal

pytestmark = [pytest.mark.slow, pytest.mark.timeout(300)]


#: Library scenarios run here with their recording and report, as a user's ``teleop scenario
#: run`` does (a channel fault and a process fault); the others with ``--no-record``, which
#: changes nothing the assertions read (the loops never wait for the recorder) and saves
#: ~7 s a scenario (16.3 against 9.5 s for ``jitter``, 2026-12-22).
RECORDED = ("corruption", "master_kill_contact")


def _in_process(name: str) -> bool:
    """Run here, not with processes: network impairments only, and not recorded."""
    return name not in RECORDED and in_process_refusal(load_scenario(name).cell_config()) is None


@pytest.mark.parametrize("name", library_names())
def test_library_scenario_passes(name, tmp_path):
    out = tmp_path / f"{name}.json"
    record = ["--out", str(tmp_path / "run")] if name in RECORDED else ["--no-record"]
    if _in_process(name):
        record = ["--in-process"]
    result = CliRunner().invoke(scenario_app, ["run", name, "--json", str(out), *record])
    assert result.exit_code == 0, result.output
    if name in RECORDED:
        assert (tmp_path / "run" / "recording.rrd").stat().st_size > 0
        assert (tmp_path / "run" / "report.html").exists()
    data = json.loads(out.read_text())
    assert data["scenario"] == name and data["passed"] is True
    assert set(data) >= {"scenario", "passed", "assertions", "summary"}
    for a in data["assertions"]:
        assert set(a) >= {"name", "passed", "value", "bound"}
        if "skipped" in a:  # a form for the other clock only (services/scenario/assert_base)
            assert a["passed"] is None and a["skipped"], a
            continue
        assert a["passed"] is (a.get("known_failure") is None), a
    assert data["summary"]["ticks"] > 0 and "metrics" in data["summary"]


def _scenario(timeline, ticks=1500, **config) -> Scenario:
    return Scenario.model_validate({
        "name": "adhoc", "motion": "free_space", "max_ticks": ticks, "seed": 21,
        "config": config, "timeline": timeline,
        "assert": [{"kind": "all_finite"}],
    })


def test_impaired_lockstep_runs_are_reproducible_bit_for_bit():
    sc = _scenario([
        {"kind": "loss", "stream": "master/pose", "probability": 0.2},
        {"kind": "burst_loss", "stream": "slave/pose", "p": 0.01, "r": 0.1},
        {"kind": "jitter", "stream": "master/pose", "mean_ticks": 3, "spread_ticks": 2},
        {"kind": "duplicate", "stream": "slave/pose", "probability": 0.1},
        {"kind": "corrupt", "stream": "master/pose", "probability": 0.02},
    ])
    first, second, here = run_scenario(sc), run_scenario(sc), run_scenario(sc, in_process=True)
    assert first.run.ok and second.run.ok
    for other in (second, here):
        assert first.run.records.equal(other.run.records) == []
        for service in ("master", "slave"):
            assert _counts(first, service) == _counts(other, service)
    assert first.run.finals["slave"]["rejected"]["undecodable"] > 0  # master/pose corrupted
    assert first.run.finals["master"]["rejected"]["duplicate"] > 0  # slave/pose duplicated
    assert first.run.finals["slave"]["rejected"]["duplicate"] == 0


def _counts(result, service: str) -> dict:
    return {k: v for k, v in result.run.finals[service]["rejected"].items() if v}


#: A library scenario of each family of network impairments the in-process runs stand for
#: (``corruption``, the one of codec rejections, runs with processes above).
FAMILIES = ("blackout_contact", "stall_contact_30ms", "rate_limit", "duplicate_reorder")


@pytest.mark.parametrize("name", FAMILIES)
def test_a_library_scenario_in_process_equals_its_run_with_processes(name):
    assert _in_process(name)
    here, there = run_scenario(name, in_process=True), run_scenario(name)
    assert there.run.ok and here.run.records.equal(there.run.records) == []
    for service in ("master", "slave"):
        assert _counts(here, service) == _counts(there, service)
    assert [a.ok for a in here.assertions] == [a.ok for a in there.assertions]


def test_an_in_process_run_refuses_process_faults_and_estop_presses():
    runner = CliRunner()
    for name, what in (("master_kill_contact", "kill"), ("estop_contact", "estop")):
        result = runner.invoke(scenario_app, ["run", name, "--in-process"])
        assert result.exit_code == 2 and f"{what} entry" in result.output, result.output
    result = runner.invoke(scenario_app, ["run", "jitter", "--in-process", "--clock",
                                          "realtime"])
    assert result.exit_code == 2 and "lockstep only" in result.output, result.output


def test_a_channel_delay_equals_a_longer_cross_site_delay_of_the_reference():
    sc = _scenario([{"kind": "delay", "stream": "master/pose", "delay_ticks": 4},
                    {"kind": "delay", "stream": "slave/pose", "delay_ticks": 4}],
                   **{"safety.stale_ticks": 30})
    result = run_scenario(sc)
    assert result.run.ok
    reference = run_reference(sc.cell_config().model_copy(
        update={"run": result.config.run.model_copy(update={"delay_ticks": 5}),
                "impairments": []})).records
    assert result.run.records.equal(reference) == []
