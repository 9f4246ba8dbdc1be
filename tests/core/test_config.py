"""Configuration: every invalid or unknown field is an error naming it; overrides compose."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

from teleop_config.cell import ConfigError, load_config
from tests.support.config_samples import FULL, with_value


@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        ({"run.bogus": 1}, "run.bogus"),
        ({"control.gains.alpha": -1.0}, "control.gains.alpha"),
        ({"run.clock": "sometimes"}, "run.clock"),
        ({"safety.stale_ticks": 0}, "safety.stale_ticks"),
        ({"master_site.physics.control_period_s": 0.0015}, "control_period_s"),
        ({"transport.cell": "a/b"}, "transport.cell"),
        ({"transport.cell": "other"}, "transport.cell"),
        ({"run.rate_hz": 500.0, "slave_site.physics.control_period_s": 0.001},
         "slave_site.physics.control_period_s"),
        ({"control.gains.master": {"stiffness_n_per_m": [1, 1, 1]}}, "master"),
        ({"run.pose_period_ticks": 0}, "run.pose_period_ticks"),
        ({"run.pose_period_ticks": 11}, "run.pose_period_ticks"),  # 2 x 11 > 20 stale ticks
        ({"run.pose_period_ticks": 4, "safety.stale_ticks": 7}, "run.pose_period_ticks"),
    ],
)
def test_invalid_fields_are_named(overrides, field):
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        load_config(overrides=overrides)


@pytest.mark.parametrize("rate", [500.0, 250.0, 2000.0])
def test_the_rate_is_one_setting(rate):
    """``run.rate_hz`` alone sets both sites' control periods (and, above 1 kHz, their
    physics steps); the reference loop then runs at that rate."""
    from services.local import run_reference

    cfg = load_config(overrides={"run.rate_hz": rate, "run.max_ticks": 200}, environ={})
    for site in (cfg.master_site, cfg.slave_site):
        assert site.physics.control_period_s == pytest.approx(1.0 / rate, abs=1e-15)
        assert site.physics.substeps == max(1, round(1000.0 / rate))
    records = run_reference(cfg).records
    assert np.all(np.isfinite(records["x_s"])) and len(records["x_s"]) == 200


def test_config_show_prints_toml_that_reads_back_with_the_sets_applied(tmp_path):
    from typer.testing import CliRunner

    from services.cli import app

    sets = ["run.rate_hz=500", "safety.auto_engage=false", "run.realtime_priority=off",
            "run.motion=free_space",
            'transport.json5_overrides={"transport/link/tx/lease" = 3000}']
    args = ["config", "show", *[a for item in sets for a in ("--set", item)]]
    result = CliRunner().invoke(app, args, env={})
    assert result.exit_code == 0, result.output
    shown = tmp_path / "shown.toml"
    shown.write_text(result.output)
    back = load_config(shown, environ={})
    assert back == load_config(overrides={"run.rate_hz": 500, "safety.auto_engage": False,
                                          "run.realtime_priority": "off",
                                          "run.motion": "free_space",
                                          "transport.json5_overrides": {
                                              "transport/link/tx/lease": 3000}}, environ={})
    assert back.run.realtime_priority is None and back.slave_site.physics.control_period_s == 0.002


@pytest.mark.parametrize(("item", "named"), [("run.rate_hz", "--set 'run.rate_hz'"),
                                             ("=5", "--set '=5'"),
                                             ("run.bogus=1", "run.bogus")])
def test_a_bad_set_is_an_error_naming_it(item, named):
    from typer.testing import CliRunner

    from services.cli import app

    result = CliRunner().invoke(app, ["sim", "--set", item], env={})
    assert result.exit_code == 2 and named in result.output, result.output


def test_file_then_environment_then_overrides(tmp_path):
    toml = tmp_path / "cell.toml"
    toml.write_text('cell = "lab1"\n[run]\ndelay_ticks = 3\nmotion = "free_space"\n')
    env = {"TELEOP__RUN__DELAY_TICKS": "5", "TELEOP__SAFETY__AUTO_ENGAGE": "false"}
    cfg = load_config(toml, {"run.motion": "release"}, environ=env)
    assert (cfg.cell, cfg.run.delay_ticks, cfg.run.motion) == ("lab1", 5, "release")
    assert cfg.safety.auto_engage is False
    as_json = tmp_path / "cell.json"
    as_json.write_text(json.dumps(cfg.model_dump(mode="json")))
    assert load_config(as_json, environ={}) == cfg


def test_unreadable_file_is_a_clear_error(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("run = [")
    with pytest.raises(ConfigError, match=r"bad\.toml"):
        load_config(bad, environ={})


def test_the_cell_name_reaches_the_key_space():
    cfg = load_config(overrides={"cell": "lab7"}, environ={})
    assert cfg.transport.cell == "lab7"


@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        ({"cell": "a/b"}, "cell"),
        ({"cell": "a b"}, "cell"),
        ({"cell": "*"}, "cell"),
        ({"control.gains.alpha": float("inf")}, "control.gains.alpha"),
        ({"control.gains.alpha": "inf"}, "control.gains.alpha"),
        ({"mapping.rotation_rpy_deg": [float("nan"), 0.0, 0.0]}, "mapping.rotation_rpy_deg.0"),
        ({"run.rate_hz": float("inf")}, "run.rate_hz"),
        ({"run.delay_ticks": 10**12}, "run.delay_ticks"),
        ({"run.delay_ticks": 60_001}, "run.delay_ticks"),
        ({"run.max_ticks": 10**9}, "run.max_ticks"),
        ({"run.hw_watchdog_ticks": 5000}, "run.hw_watchdog_ticks"),
        ({"run.motion": "nosuch"}, "run.motion"),
        ({"run.cpu_affinity": {"master": [4096]}}, "run.cpu_affinity"),
        ({"safety.hold_bandwidth_rad_per_s": 1e308}, "safety.hold_bandwidth_rad_per_s"),
        ({"safety.stale_ticks": 10**21}, "safety.stale_ticks"),
        ({"slave_site.ft_sensor.seed": -1}, "slave_site.ft_sensor.seed"),
        ({"recorder.sinks.bind": "bad host"}, "recorder.sinks.bind"),
        ({"recorder.recording_id": "a b"}, "recorder.recording_id"),
        ({"impairments": [{"kind": "blackout", "stream": "master/pose", "start_tick": 1,
                           "end_tick": 10**21}]}, "impairments.0.end_tick"),
        ({"impairments": [{"kind": "delay", "stream": "master/pose", "delay_ms": 1e9}]},
         "impairments.0.delay_ms"),
    ],
)
def test_non_finite_and_out_of_bounds_values_are_named(overrides, field):
    with pytest.raises(ConfigError, match="\n  " + re.escape(field) + "[.:]"):
        load_config(overrides=overrides, environ={})


def test_infinity_from_the_environment_is_refused():
    with pytest.raises(ConfigError, match=r"control\.gains\.alpha: must be a finite number"):
        load_config(environ={"TELEOP__CONTROL__GAINS__ALPHA": "inf"})


def test_a_field_inside_a_scalar_is_an_error_not_a_crash(tmp_path):
    toml = tmp_path / "c.toml"
    toml.write_text("[run]\ndelay_ticks = 3\n")
    with pytest.raises(ConfigError, match=r"run\.delay_ticks: TELEOP__RUN__DELAY_TICKS__X"):
        load_config(toml, environ={"TELEOP__RUN__DELAY_TICKS__X": "1"})


@pytest.mark.parametrize("off", ["off", "OFF", 0, "0"])
def test_normal_scheduling_can_be_written_in_toml_and_the_environment(tmp_path, off):
    toml = tmp_path / "c.toml"
    value = repr(off) if isinstance(off, str) and off != "0" else str(off)
    toml.write_text(f"[run]\nrealtime_priority = {value.replace(chr(39), chr(34))}\n"
                    'cpu_dma_latency_us = "off"\ncpu_affinity = "off"\n')
    cfg = load_config(toml, environ={})
    assert (cfg.run.realtime_priority, cfg.run.cpu_dma_latency_us, cfg.run.cpu_affinity) == (
        None, None, None)
    env = load_config(environ={"TELEOP__RUN__REALTIME_PRIORITY": str(off)})
    assert env.run.realtime_priority is None
    assert load_config(environ={"TELEOP__RUN__REALTIME_PRIORITY": "60"}).run.realtime_priority == 60
    with pytest.raises(ConfigError, match=r"run\.realtime_priority"):
        load_config(environ={"TELEOP__RUN__REALTIME_PRIORITY": "1"})


def test_derived_configs_are_validated_again():
    from pydantic import ValidationError

    from teleop_config.cell import with_updates

    cfg = load_config(environ={})
    with pytest.raises(ValidationError, match="cell"):
        with_updates(cfg.transport, cell="a/b")
    with pytest.raises(ValidationError, match="recording_id"):
        with_updates(cfg.recorder, recording_id="has space")
    moved = with_updates(cfg, cell="lab2")
    assert (moved.cell, moved.transport.cell) == ("lab2", "lab2")


def test_the_full_config_has_every_kind_of_impairment():
    """A new kind of impairment (services.faults) belongs in FULL: its fields need bounds."""
    import typing

    from teleop_config.faults.impairment import Impairment

    union = typing.get_args(Impairment)[0]
    kinds = {m.model_fields["kind"].default for m in typing.get_args(union)}
    assert kinds == {e["kind"] for e in FULL["impairments"]}


@pytest.mark.slow
def test_every_numeric_field_has_a_bound():
    from teleop_config import bounds as config_bounds
    from teleop_config.cell import CellConfig

    cfg = load_config(overrides=FULL, environ={})
    own = {f"run.{name}" for name in CellConfig.model_fields["run"].annotation.model_fields}
    unbounded = [path for path, value in config_bounds.leaves(cfg)
                 if isinstance(value, int | float) and not isinstance(value, bool)
                 and config_bounds.rule_for(path) is None
                 and not any(path == o or path.startswith(o + ".") for o in own)
                 and path != "recorder.batch_ticks"]
    assert unbounded == []
    # and every one of those fields refuses a huge value (and inf, nan), naming itself
    for path, value in config_bounds.leaves(cfg):
        if isinstance(value, int | float) and not isinstance(value, bool) and \
                not path.startswith("transport."):
            bad = [10**30] if isinstance(value, int) else [1e300, math.inf, -math.inf, math.nan]
            for huge in bad:
                _refused_naming(with_value(FULL, path, huge), path)


def _refused_naming(doc: dict, path: str) -> None:
    """``doc`` is refused, and the error names ``path``, its tuple or its section (whose own
    check may come first; a union's tag, ``impairments.0.delay.end_tick``, is no part of the
    path)."""
    with pytest.raises(ConfigError) as err:
        load_config(overrides=doc, environ={})
    parts = path.split(".")
    named = [".".join(p for p in n.split(".") if p in parts)
             for n in re.findall(r"\n  ([\w.]+):", str(err.value))]
    assert any(path == n or path.startswith(n + ".") for n in named), (path, err.value)
