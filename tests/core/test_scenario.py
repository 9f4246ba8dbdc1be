"""Scenario files: parsing, validation errors naming file and field, the library, the CLI."""

from __future__ import annotations

import json
import re

import pytest
from typer.testing import CliRunner

from services.faults.process import ProcessFault
from services.scenario import ScenarioError, library_names, load_scenario
from services.scenario.assertions import AssertionResult
from services.scenario.cli import scenario_app

GOOD = """
name = "tiny"
description = "a test"
motion = "free_space"
max_ticks = 1200
seed = 4

[config]
"safety.stale_ticks" = 30

[[timeline]]
kind = "loss"
stream = "master/pose"
probability = 0.1

[[timeline]]
kind = "kill"
name = "k"
service = "master"
at_tick = 900

[[assert]]
kind = "hold_within"
event = "k"
ticks = 31
"""


def write(tmp_path, text: str, name: str = "tiny.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_a_scenario_file_becomes_a_cell_config(tmp_path):
    sc = load_scenario(write(tmp_path, GOOD))
    cfg = sc.cell_config()
    assert cfg.run.motion == "free_space" and cfg.run.max_ticks == 1200
    assert cfg.safety.stale_ticks == 30
    assert [e.kind for e in cfg.impairments] == ["loss", "kill"]
    assert cfg.impairments[0].seed == 4, "the scenario's seed reaches its impairments"
    assert [f.label for f in sc.process_faults] == ["k"]
    assert cfg.transport.prefix != sc.cell_config().transport.prefix, "unique per run"


@pytest.mark.parametrize(("change", "expected"), [
    (("probability = 0.1", "probability = 2"), "tiny.toml: invalid scenario"),
    (("probability = 0.1", "probability = 2"), "timeline.0.loss.probability"),
    (('motion = "free_space"', 'motion = "juggling"'), "motion: unknown 'juggling'"),
    (('motion = "free_space"', 'operator = "free_space"'), "operator: renamed to motion"),
    (('event = "k"', 'event = "nope"'), "event 'nope' is not in the timeline"),
    (("ticks = 31", "tick = 31"), "assert.0.hold_within.tick"),
    (('"safety.stale_ticks" = 30', '"safety.stale_tick" = 30'), "safety.stale_tick"),
    (('"safety.stale_ticks" = 30', '"run.max_ticks" = 30'), "config: ['run.max_ticks']"),
    (("max_ticks = 1200", "max_ticks = 1200\nduration_s = 2.0"), "max_ticks, duration_s"),
    (('name = "tiny"', 'name = "Tiny Run"'), "name"),
    (("seed = 4", "seed = 4\ncolour = 1"), "colour"),
])
def test_errors_name_the_file_and_the_field(tmp_path, change, expected):
    path = write(tmp_path, GOOD.replace(*change))
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    assert expected in str(err.value)


def test_a_toml_syntax_error_names_the_file(tmp_path):
    with pytest.raises(ScenarioError, match=r"broken\.toml"):
        load_scenario(write(tmp_path, "name = ", "broken.toml"))


def test_unknown_scenario_lists_the_library():
    with pytest.raises(ScenarioError, match="blackout_contact"):
        load_scenario("no_such_scenario")


def test_the_library_is_complete_and_valid():
    names = library_names()
    assert len(names) >= 10
    kinds = set()
    for name in names:
        sc = load_scenario(name)
        assert sc.name == name, "file name = scenario name"
        assert sc.clock == "sim" and sc.assertions and sc.description
        kinds |= {e.kind for e in sc.timeline}
        assert any(a.kind in ("all_finite", "torque_within_limits") for a in sc.assertions)
        for e in sc.process_faults:
            assert isinstance(e, ProcessFault)
    assert kinds >= {"delay", "jitter", "loss", "burst_loss", "duplicate", "reorder",
                     "corrupt", "blackout", "stall", "rate_limit", "kill", "freeze", "restart",
                     "estop"}


def test_known_failures_fail_the_scenario_only_when_they_pass():
    def r(passed, known=None):
        return AssertionResult("a", passed, 1, 2, known)

    assert r(True).ok and not r(False).ok
    assert r(False, "why").ok and r(False, "why").verdict == "XFAIL"
    assert not r(True, "why").ok and r(True, "why").verdict == "XPASS"


def test_cli_list_and_show():
    runner = CliRunner()
    out = runner.invoke(scenario_app, ["list", "--json"])
    assert out.exit_code == 0, out.output
    rows = json.loads(out.output[out.output.index("["):])
    assert {r["name"] for r in rows} == set(library_names())
    out = runner.invoke(scenario_app, ["show", "blackout_contact"])
    assert out.exit_code == 0 and 'kind = "blackout"' in out.output
    out = runner.invoke(scenario_app, ["run", "no_such_scenario"])
    assert out.exit_code == 2


def test_the_annotated_example_of_docs_faults_md_is_valid(tmp_path):
    import re
    from pathlib import Path

    text = (Path(__file__).parents[2] / "docs" / "faults.md").read_text()
    block = re.search(r"```toml\n(.*?)```", text, re.S).group(1)
    sc = load_scenario(write(tmp_path, block, "cut_and_kill.toml"))
    assert [e.label for e in sc.timeline] == ["cut", "cut_back", "jitter", "kill"]
    assert sum(a.known_failure is not None for a in sc.assertions) == 1


def test_signals_leave_out_rows_a_controller_did_not_fill():
    """Realtime: a controller that missed a hardware tick leaves zeros in its row; a signal
    over the slave's rows skips them instead of reading a jump to the origin."""
    from types import SimpleNamespace

    import numpy as np

    from services.scenario.checks_values import Signal

    n = 100
    x_s = np.tile([0.6, 0.0, 0.45], (n, 1))
    eps_s = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
    x_s[40:45], eps_s[40:45] = 0.0, 0.0  # five unfilled rows
    arrays = {"x_s": x_s, "eps_s": eps_s}
    filled = {"slave": np.any(eps_s != 0.0, axis=1)}
    ctx = SimpleNamespace(n=n, records=SimpleNamespace(arrays=arrays),
                          filled=lambda service: filled.get(service, np.ones(n, bool)))
    check = Signal(quantity="slave_drift_mm", max=1.0)
    result = check.evaluate(ctx)
    assert result.passed and result.value == 0.0
    filled["slave"] = np.ones(n, bool)  # the same zeros taken as data: a 750 mm "drift"
    assert not check.evaluate(ctx).passed


def test_records_complete_in_realtime_compares_rows_received_with_rows_produced():
    """Logic only (a stand-in context): the realtime form of ``records_complete``. The real
    runs are `teleop scenario run NAME --clock realtime` (docs/faults.md)."""
    from types import SimpleNamespace

    from services.scenario.checks_run import RecordsComplete
    from teleop_config.cell import load_config

    def ctx(rows, produced, clock="realtime", complete=False, n=100):
        finals = {k: {"loop": {"ticks": v}} for k, v in produced.items()}
        run = SimpleNamespace(rows=rows, finals=finals, complete=complete)
        return SimpleNamespace(config=load_config(None, {"run.clock": clock}), run=run, n=n)

    every = {"master-hw": 100, "master": 97, "slave": 99, "slave-hw": 100}
    check = RecordsComplete()
    assert check.evaluate(ctx(every, every)).passed  # skipped controller ticks are fine
    lost = dict(every, slave=98)  # one produced row never arrived
    result = check.evaluate(ctx(lost, every))
    assert not result.passed and result.value["slave"] == [98, 99]
    short_hw = dict(every, **{"slave-hw": 90})  # a hardware loop that did not run every tick
    assert not check.evaluate(ctx(short_hw, short_hw)).passed
    # ... unless it joined at tick 6 (a restart) and reports 4 ticks skipped (stopped)
    joined = ctx(short_hw, short_hw)
    joined.run.finals["slave-hw"]["loop"].update(first_tick=6, skipped_ticks=4)
    assert check.evaluate(joined).passed
    joined.run.finals["slave-hw"]["loop"].update(skipped_ticks=3)
    assert not check.evaluate(joined).passed
    no_final = {k: v for k, v in every.items() if k != "master"}
    assert not check.evaluate(ctx(every, no_final)).passed
    # Lockstep keeps the strict form: every service, every tick.
    assert not check.evaluate(ctx(every, every, clock="sim", complete=False)).passed
    assert check.evaluate(ctx(every, every, clock="sim", complete=True)).passed


class _Records:
    def __init__(self, arrays: dict) -> None:
        self.arrays, self.n = arrays, len(next(iter(arrays.values())))

    def __getitem__(self, key: str):
        return self.arrays[key]


def _stand_in(clock: str, age_s):
    """Logic only: a context with the slave's ages and the config of ``clock``."""
    from types import SimpleNamespace

    import numpy as np

    from teleop_config.cell import load_config

    records = _Records({"age_s": np.asarray(age_s, dtype=float)})
    return SimpleNamespace(config=load_config(None, {"run.clock": clock}), n=records.n,
                           records=records, filled=lambda service: np.ones(records.n, bool))


def test_an_assertion_takes_the_form_of_the_runs_clock():
    """``realtime = {...}`` replaces fields on that clock only; ``skip`` leaves it out."""
    from services.scenario.checks_values import Signal

    ages = [5] * 90 + [6] * 8 + [40, 41]  # realtime: a stall at the end
    exact = Signal(quantity="age_s", statistic="all", min=5, max=5,
                   realtime={"statistic": "median", "min": 5, "max": 7})
    sim = exact.evaluate_on(_stand_in("sim", ages))
    assert not sim.passed and sim.value == [5.0, 41.0]  # the lockstep form is exact
    rt = exact.evaluate_on(_stand_in("realtime", ages))
    assert rt.passed and rt.value == 5.0 and rt.verdict == "PASS"
    skipped = Signal(quantity="age_s", max=5, sim={"skip": "realtime only"})
    result = skipped.evaluate_on(_stand_in("sim", ages))
    assert result.verdict == "SKIP" and result.ok and result.passed is None
    assert result.as_json()["skipped"] == "realtime only"
    assert not skipped.evaluate_on(_stand_in("realtime", ages)).passed


@pytest.mark.parametrize(("form", "message"), [
    ({"maxx": 7}, "realtime: maxx"),
    ({"statistic": "mode"}, "realtime: statistic"),
    ({"skip": "why", "max": 3}, "realtime.skip: give only a reason"),
    ({"skip": ""}, "realtime.skip"),
])
def test_a_bad_clock_form_fails_at_load_naming_the_field(tmp_path, form, message):
    from services.scenario.model import ScenarioError, load_scenario

    inline = "{ " + ", ".join(f"{k} = {json.dumps(v)}" for k, v in form.items()) + " }"
    path = tmp_path / "bad.toml"
    path.write_text('name = "bad"\ndescription = "x"\nmotion = "free_space"\n'
                    'max_ticks = 100\n[[assert]]\nkind = "signal"\nquantity = "age_s"\n'
                    f'max = 5\nrealtime = {inline}\n')
    with pytest.raises(ScenarioError, match=re.escape(message)):
        load_scenario(path)


def test_rejections_are_expected_only_for_the_ticks_the_sender_sent():
    """Logic only: a realtime controller skips ticks; their messages were never sent, so
    no injection is expected for them (and a held-back copy may count out_of_order)."""
    from types import SimpleNamespace

    import numpy as np

    from services.scenario.checks_run import RejectionsMatch
    from teleop_config.cell import load_config

    dup = {"kind": "duplicate", "stream": "master/pose", "probability": 1.0}
    hold = {"kind": "reorder", "stream": "master/pose", "probability": 1.0, "by_ticks": 3,
            "start_tick": 50}
    n, sent = 100, np.ones(100, bool)
    sent[10:20] = False  # ten ticks the master controller skipped

    def ctx(clock, counted, impairments=(dup,)):
        config = load_config(None, {"run.clock": clock, "impairments": list(impairments)})
        run = SimpleNamespace(finals={"slave": {"rejected": {"duplicate": counted}}})
        return SimpleNamespace(config=config, n=n, rate_hz=1000.0, run=run,
                               filled=lambda service: sent if service == "master" else None)

    check = RejectionsMatch(receiver="slave", stream="master/pose", what="duplicate")
    result = check.evaluate(ctx("realtime", 90))
    assert result.passed and result.bound == [87, 90]
    assert not check.evaluate(ctx("realtime", 100)).passed  # 10 copies never sent
    # held back from tick 50 on: those copies may arrive after newer poses (out_of_order)
    result = check.evaluate(ctx("realtime", 45, (dup, hold)))
    assert result.passed and result.bound[0] <= 40 and result.bound[1] == 90
    assert not check.evaluate(ctx("sim", 45, (dup, hold))).passed  # lockstep stays exact
