"""``teleop tune``: the gain-selection report (services/tune)."""

from __future__ import annotations

import contextlib
import io
import json
import os

import numpy as np
import pytest
from rich.console import Console

from services.tune import find_check, render_report, tune_command
from services.tune.delay_check import PASSIVE, configured_rtt_ticks
from services.tune.plant import arm_models, axis_plant
from teleop_config.cell import load_config

SAMPLES = 20


@pytest.fixture(autouse=True)
def _no_env_overrides(monkeypatch):
    for key in list(os.environ):
        if key.startswith("TELEOP__"):
            monkeypatch.delenv(key)


def run_json(capsys, path=None, **kw) -> tuple[int, dict]:
    code = tune_command(path, json_out=True, samples=SAMPLES, **kw)
    return code, json.loads(capsys.readouterr().out)


def write(tmp_path, text: str):
    path = tmp_path / "cell.toml"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def default_run() -> tuple[int, dict]:
    """``tune_command(None, json_out=True)``: its exit code and its parsed output."""
    out = io.StringIO()
    with pytest.MonkeyPatch.context() as mp:
        for key in list(os.environ):
            if key.startswith("TELEOP__"):
                mp.delenv(key)
        with contextlib.redirect_stdout(out):
            code = tune_command(None, json_out=True, samples=SAMPLES)
    return code, json.loads(out.getvalue())


@pytest.fixture(scope="module")
def default_report(default_run):
    return default_run[1]


@pytest.mark.slow
def test_default_config_passes_every_check(default_run):
    code, report = default_run
    assert code == 0
    assert report["summary"] == {"passed": True, "failed": [], "exit_code": 0,
                                 "line": report["summary"]["line"]}
    statuses = {c["name"]: c["status"] for c in report["checks"]}
    assert statuses == {
        "K_pm = α K_ps": "PASS", "K_vm = α K_vs": "PASS", "positivity": "PASS",
        "force scaling": "INFO", "mean eigenvalue σ < 0": "PASS",
        "preload limit cycles (eqs. 64-65)": "PASS", "delay margin": "PASS",
    }


@pytest.mark.slow
def test_default_numbers(default_report):
    cfg = load_config(None, environ={})
    g = cfg.control.gains
    scaling = find_check(default_report, "force scaling")["values"]
    assert scaling["alpha_times_scale"] == pytest.approx(g.alpha * cfg.mapping.scale)
    sigma = find_check(default_report, "mean eigenvalue σ < 0")["values"]
    assert sigma["samples"] == SAMPLES
    assert sigma["min"] <= sigma["median"] <= sigma["max"] < 0.0
    assert sigma["min"] <= sigma["home"] <= sigma["max"]
    joints = find_check(default_report, "preload limit cycles (eqs. 64-65)")["values"]["joints"]
    actuated = [j for j in joints if j["actuated"]]
    assert len(actuated) == 5
    assert all(not j["limit_cycle"] and j["damping_margin_nm_s_per_rad"] > 0 for j in actuated)
    assert all(j["preload_nm"] > 0 for j in actuated)
    delay = find_check(default_report, "delay margin")["values"]
    assert delay["configured_rtt_ticks"] == 2 * cfg.run.delay_ticks
    by_case = {c["case"]: c for c in delay["cases"]}
    assert {"free x", "free y", "free z", "wall x"} <= set(by_case)
    for name in ("free x", "free y", "free z"):
        c = by_case[name]
        assert delay["configured_rtt_ms"] < c["rtt_ms"] <= delay["max_rtt_ms"]
        curve = dict(c["spectral_radius_by_rtt"])
        assert curve[c["rtt_ms"] - 1.0] <= 1.0 < curve[c["rtt_ms"]]
        assert c["radius_at_configured_rtt"] < 1.0
    wall = by_case["wall x"]  # the stiff wall pins the slave: loop gain < 1, no margin
    assert wall["loop_gain_peak"] < 1.0 and wall["rtt_ms"] is None
    assert delay["smallest_margin_ms"] == min(c["rtt_ms"] for c in delay["cases"]
                                              if c["rtt_ms"] is not None)


@pytest.mark.slow
def test_text_report_names_every_check(default_report):
    buf = io.StringIO()
    render_report(default_report, Console(file=buf, width=120))
    out = buf.getvalue()
    for name in ("K_pm = α K_ps", "mean eigenvalue", "preload limit cycles", "delay margin",
                 "spectral radius", "checks pass"):
        assert name in out


@pytest.mark.slow
def test_gains_violating_the_stability_relation_fail(tmp_path, capsys):
    path = write(tmp_path, """
[control.gains]
alpha = 0.25
allow_unstable_gains = true
[control.gains.master]
stiffness_n_per_m = [800.0, 500.0, 500.0]
stiffness_nm = [50.0, 50.0, 50.0]
damping_n_s_per_m = [10.0, 10.0, 10.0]
damping_nm_s = [0.75, 0.75, 0.75]
""")
    code, report = run_json(capsys, path)
    assert code == 1
    assert report["summary"]["failed"] == ["K_pm = α K_ps"]
    check = find_check(report, "K_pm = α K_ps")
    assert check["status"] == "FAIL" and check["values"]["violated_axes"] == ["x"]
    assert "violated on x" in check["detail"]
    assert find_check(report, "K_vm = α K_vs")["status"] == "PASS"
    ratio = find_check(report, "force scaling")["values"]["ratio_per_axis"]
    assert ratio[0] == pytest.approx(1.5 * 800.0 / 2000.0)
    assert report["config"] == str(path)


@pytest.mark.slow
def test_round_trip_beyond_the_margin_fails_unless_passive(tmp_path, capsys):
    text = "[run]\ndelay_ticks = 100\n[safety]\nstale_ticks = 220\n"
    code, report = run_json(capsys, write(tmp_path, text))
    delay = find_check(report, "delay margin")
    assert code == 1 and report["summary"]["failed"] == ["delay margin"]
    assert delay["values"]["configured_rtt_ms"] == 200.0
    assert delay["values"]["smallest_margin_ms"] <= 200.0
    assert "RTT ≥ the" in delay["detail"]
    code, report = run_json(capsys, write(tmp_path, text + "[control.passivity]\nenabled = true\n"))
    delay = find_check(report, "delay margin")
    assert code == 0 and delay["status"] == "PASS"
    assert delay["values"]["passivity"]["margin"] == PASSIVE and PASSIVE in delay["detail"]


def test_delay_impairments_count_in_the_round_trip():
    cfg = load_config(None, {"impairments": [
        {"kind": "delay", "stream": "master/pose", "delay_ms": 24.0},
        {"kind": "delay", "stream": "slave/pose", "delay_ticks": 10},
    ]}, environ={})
    assert configured_rtt_ticks(cfg) == 2 + 24 + 10


def test_the_split_rate_hold_counts_in_the_round_trip():
    """A pose every 4 ticks is up to 3 ticks older when used, each way."""
    cfg = load_config(None, {"run": {"pose_period_ticks": 4, "delay_ticks": 2}}, environ={})
    assert configured_rtt_ticks(cfg) == 2 * (2 + 3)


def test_unloadable_config_exits_2(tmp_path, capsys):
    assert tune_command(write(tmp_path, "[control]\nno_such_field = 1\n")) == 2
    assert "no_such_field" in capsys.readouterr().err


def test_master_is_seen_through_the_position_scale():
    """``J' = diag(sR, R) J``: the master's Cartesian mass and the hand divide by s²."""
    plants = []
    for scale in (1.0, 2.0):
        cfg = load_config(None, {"mapping.scale": scale}, environ={})
        master, slave = arm_models(cfg)
        plants.append(axis_plant(cfg, master, slave, "y"))
    one, two = plants
    assert two.master_mass_kg == pytest.approx(one.master_mass_kg / 4.0)
    assert two.hand_stiffness_n_per_m == pytest.approx(one.hand_stiffness_n_per_m / 4.0)
    assert two.slave_mass_kg == pytest.approx(one.slave_mass_kg)
    # the orientation held by the coupling makes the arm heavier along the axis
    assert one.slave_mass_kg >= one.slave_mass_rotation_free_kg > 0.0
    M, J = master.M, master.J
    Lam = np.linalg.inv(J @ np.linalg.solve(M, J.T))
    assert two.master_mass_kg == pytest.approx(Lam[1, 1])
