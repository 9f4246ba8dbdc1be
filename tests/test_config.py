"""Configuration: every invalid or unknown field is an error naming it; overrides compose."""

from __future__ import annotations

import json

import pytest

from services.config import ConfigError, load_config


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
        ({"run.rate_hz": 500.0}, "control_period_s"),
        ({"control.gains.master": {"stiffness_n_per_m": [1, 1, 1]}}, "master"),
    ],
)
def test_invalid_fields_are_named(overrides, field):
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        load_config(overrides=overrides)


def test_file_then_environment_then_overrides(tmp_path):
    toml = tmp_path / "cell.toml"
    toml.write_text('cell = "lab1"\n[run]\ndelay_ticks = 3\nscenario = "free_space"\n')
    env = {"TELEOP__RUN__DELAY_TICKS": "5", "TELEOP__SAFETY__AUTO_ENGAGE": "false"}
    cfg = load_config(toml, {"run.scenario": "release"}, environ=env)
    assert (cfg.cell, cfg.run.delay_ticks, cfg.run.scenario) == ("lab1", 5, "release")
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
