"""``teleop scenario run``: a bound set too tight fails with a clear message, and a run
writes its recording and report."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from services.cli import app
from tests.support.configs import unique_prefix

pytestmark = pytest.mark.timeout(300)

TIGHT = """
name = "too_tight"
description = "free space with a tracking bound no controller can meet"
motion = "free_space"
clock = "sim"
max_ticks = 900

[config]
"transport.prefix" = "{prefix}"

[[assert]]
kind = "metric"
metric = "position_rms_mm"
max = 0.000001

[[assert]]
kind = "all_finite"
"""


@pytest.mark.slow
def test_a_bound_too_tight_fails_with_a_clear_message_and_the_run_is_recorded(tmp_path):
    path = tmp_path / "too_tight.toml"
    path.write_text(TIGHT.format(prefix=unique_prefix()))
    out = tmp_path / "out"
    result = CliRunner().invoke(app, ["scenario", "run", str(path), "--out", str(out),
                                      "--json", str(tmp_path / "r.json")])
    assert result.exit_code == 1, result.output
    assert "FAIL" in result.output and "position_rms_mm" in result.output
    assert "PASS  all_finite" in result.output or "PASS all_finite" in result.output
    assert (out / "recording.rrd").stat().st_size > 0
    assert (out / "report.html").exists()
    # one verdict: the report's is the scenario's (its assertions), the demo bounds n/a
    md = (out / "report.md").read_text()
    assert "Verdict: FAILED (scenario too_tight: its assertions)" in md
    assert "| FAIL | position_rms_mm |" in md and "n/a (demo: ≤ 2.0) | n/a |" in md
    later = CliRunner().invoke(app, ["report", str(out), "--out", str(tmp_path / "again")])
    assert later.exit_code == 0 and "verdict: FAILED (scenario too_tight" in later.output
    import json

    data = json.loads((tmp_path / "r.json").read_text())
    assert data["passed"] is False
    failed = [a for a in data["assertions"] if not a["passed"]]
    assert [a["name"] for a in failed] == ["metric position_rms_mm"] or len(failed) == 1


def test_the_clock_override_is_checked_and_reaches_the_config():
    from services.scenario import load_scenario

    result = CliRunner().invoke(app, ["scenario", "run", "jitter", "--clock", "wall"])
    assert result.exit_code == 2 and "clock" in result.output
    sc = load_scenario("jitter")
    assert sc.clock == "sim"
    assert sc.with_clock("realtime").cell_config().run.clock == "realtime"
    assert sc.cell_config().run.clock == "sim", "the library file itself is unchanged"


@pytest.mark.slow
def test_run_all_runs_the_named_library_scenarios_and_reports_each(tmp_path):
    out = tmp_path / "all.json"
    result = CliRunner().invoke(app, ["scenario", "run-all", "--only",
                                      "delay_rtt50_default_watchdog", "--json", str(out)])
    assert result.exit_code == 0, result.output
    assert "PASS delay_rtt50_default_watchdog" in result.output
    assert "1/1 scenarios passed" in result.output
    (entry,) = json.loads(out.read_text())
    assert entry["scenario"] == "delay_rtt50_default_watchdog" and entry["passed"] is True
    # its timeline in ticks, which the report shades in its plots
    from services.scenario import load_scenario

    timeline = load_scenario("delay_rtt50_default_watchdog").timeline
    assert [e["label"] for e in entry["events"]] == [t.label for t in timeline]
    assert all(e["end"] is None or 0 <= e["start"] <= e["end"] for e in entry["events"])


def test_run_all_refuses_an_unknown_name_and_a_bad_clock():
    assert CliRunner().invoke(app, ["scenario", "run-all", "--only", "nope"]).exit_code == 2
    bad = CliRunner().invoke(app, ["scenario", "run-all", "--clock", "wall"])
    assert bad.exit_code == 2 and "clock" in bad.output


@pytest.mark.parametrize(("line", "field"), [
    ("duration_s = inf", "duration_s"), ("duration_s = nan", "duration_s"),
    ("max_ticks = 1_000_000_000_000", "max_ticks"), ("timeout_s = 1e308", "timeout_s"),
    ("[config]\n\"control.gains.alpha\" = inf", "control.gains.alpha"),
    ("[[timeline]]\nkind = \"blackout\"\nstream = \"master/pose\"\nstart_tick = 1\n"
     "end_tick = 1_000_000_000_000_000_000_000", "end_tick"),
])
def test_a_scenario_with_a_number_out_of_bounds_is_refused_naming_it(tmp_path, line, field):
    path = tmp_path / "bad.toml"
    path.write_text(f'name = "bad"\nmotion = "demo"\n{line}\n')
    result = CliRunner().invoke(app, ["scenario", "run", str(path), "--no-record"])
    assert result.exit_code == 2, result.output
    assert "bad.toml" in result.output and field in result.output
    assert isinstance(result.exception, SystemExit)


def test_a_motion_given_as_a_fault_scenario_is_refused_naming_both_words():
    """``teleop scenario run wall_contact``: wall_contact is the operator's motion; the error
    says so, how to run it, and lists the fault scenarios."""
    from services.scenario import library_names

    result = CliRunner().invoke(app, ["scenario", "run", "wall_contact", "--no-record"])
    assert result.exit_code == 2, result.output
    assert ("wall_contact is a motion (the operator's script), not a fault scenario: "
            "teleop demo --motion wall_contact") in " ".join(result.output.split())
    assert all(name in result.output for name in library_names()), result.output
