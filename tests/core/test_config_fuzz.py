"""Random configuration documents, environment variables and CLI arguments through the real
entry points (``teleop config show --config FILE``, ``teleop sim``, ``teleop demo``): every
input is either accepted or refused with exit code 2 and an error naming the field (or the
file) — never a traceback, never another exit code.

Values are drawn of every type TOML has, with the ones that broke things before weighted in:
``inf``, ``nan``, integers beyond 64 bits, strings with '/', '*' and spaces, unknown fields,
a field set inside a scalar.
"""

from __future__ import annotations

import json
import math
import re

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from services.cli import app
from teleop_config import bounds as config_bounds
from teleop_config.cell import load_config
from tests.support.config_samples import FULL, nested

FUZZ = settings(max_examples=50, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow])


def _field_paths() -> list[str]:
    """Every field of the full config, tuples as one field (TOML sets them whole)."""
    cfg = load_config(overrides=FULL, environ={})
    paths = {re.sub(r"(\.\d+)+$", "", p) for p, _ in config_bounds.leaves(cfg)}
    return sorted(p for p in paths if not p.startswith("transport.json5_overrides."))


PATHS = _field_paths()
SECTIONS = sorted({p.split(".")[0] for p in PATHS})

_SPECIAL_FLOATS = st.sampled_from([math.inf, -math.inf, math.nan, 1e308, -1e308, 5e-324, 0.0])
_HUGE_INTS = st.sampled_from([10**12, 10**18, 2**63, 10**21, 10**30, -(10**21), -1, 0])
_BAD_STRINGS = st.sampled_from(["a/b", "a b", "*", "", "inf", "nan", "off", "None", "$x",
                                "#", "?", "é", "\t", "x" * 300, "1e308", "-1", "tcp/"])
SCALARS = st.one_of(
    _SPECIAL_FLOATS, _HUGE_INTS, _BAD_STRINGS, st.booleans(),
    st.floats(0.0, 10.0), st.integers(0, 100),  # plausible values: accepted or at a bound
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(10**25), max_value=10**25),
    st.text(max_size=12),
)
VALUES = st.recursive(
    SCALARS,
    lambda inner: st.one_of(st.lists(inner, max_size=7),
                            st.dictionaries(st.text(min_size=1, max_size=8), inner,
                                            max_size=3)),
    max_leaves=8,
)


def toml_value(value) -> str:
    """``value`` as a TOML value (tables inline), including inf and nan."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False).replace("\x7f", "\\u007f")
    if isinstance(value, list | tuple):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {toml_value(v)}"
                               for k, v in value.items()) + "}"
    raise TypeError(type(value))


def toml_document(doc: dict) -> str:
    return "".join(f"{json.dumps(k)} = {toml_value(v)}\n" for k, v in doc.items())


def _set(doc: dict, path: str, value) -> dict:
    node = doc
    *head, last = path.split(".")
    for key in head:
        if isinstance(node, list):
            node = node[int(key)]
        else:
            node = node.setdefault(key, {})
    if isinstance(node, list):
        node[int(last)] = value
    else:
        node[last] = value
    return doc


def _base() -> dict:
    """The full config as one document (every path of PATHS exists in it)."""
    return nested(FULL)


def _check(result, names: list[str] | None = None, ran: bool = False) -> None:
    """Accepted (exit 0), or refused with exit 2 and an error naming one of ``names``;
    ``ran``: a run may also end with exit 1, a metric out of bounds ("FAILED: ...")."""
    assert "Traceback" not in result.output, result.output
    assert result.exception is None or isinstance(result.exception, SystemExit), (
        repr(result.exception), result.output)
    if ran and result.exit_code == 1:
        assert "FAILED: " in result.output and " > " in result.output, result.output
        return
    assert result.exit_code in (0, 2), (result.exit_code, result.output)
    if result.exit_code == 2:
        assert "error:" in result.output or "Error" in result.output, result.output
        if names is not None:
            assert any(n in result.output for n in names), (names, result.output)


def _show(tmp_path, text: str, env: dict | None = None):
    path = tmp_path / "cell.toml"
    path.write_text(text, encoding="utf-8")
    return CliRunner().invoke(app, ["config", "show", "--config", str(path)], env=env or {})


def _named(path: str) -> list[str]:
    """What an error about ``path`` may name: the field, or one of its sections (whose own
    check saw it first), with a union's tag (``impairments.0.delay.``) left out."""
    parts = path.split(".")
    return [".".join(parts[:i]) for i in range(len(parts), 0, -1)
            if not parts[:i][-1].isdigit()]


#: What broke things before, drawn as often as everything else together.
WEIGHTED = st.one_of(st.sampled_from([math.inf, -math.inf, math.nan]), _SPECIAL_FLOATS,
                     _HUGE_INTS, _BAD_STRINGS, VALUES)


@settings(FUZZ, max_examples=80)
@given(path=st.sampled_from(PATHS), value=WEIGHTED)
@pytest.mark.slow
def test_one_field_of_any_value_is_accepted_or_named(tmp_path, path, value):
    result = _show(tmp_path, toml_document(_set(_base(), path, value)))
    _check(result, _named(path) + ["cell.toml"])
    if result.exit_code == 0:  # accepted: show's TOML reads back as the same config
        shown = tmp_path / "shown.toml"
        shown.write_text(result.output, encoding="utf-8")
        assert load_config(shown, environ={}) == load_config(tmp_path / "cell.toml", environ={})


KEYS = st.one_of(st.sampled_from(PATHS + SECTIONS),
                 st.text(alphabet="abcdefghijklmnopqrstuvwxyz_.", min_size=1, max_size=20))


@FUZZ
@given(entries=st.lists(st.tuples(KEYS, VALUES), min_size=1, max_size=6))
def test_random_documents_are_accepted_or_refused_cleanly(tmp_path, entries):
    doc: dict = {}
    lines = []
    for key, value in entries:
        try:
            _set(doc, key.strip("."), value)
        except (AttributeError, TypeError, ValueError, IndexError):
            pass  # key inside a scalar: the TOML line below says it anyway
        lines.append(f"{'.'.join(json.dumps(k) for k in key.strip('.').split('.') if k)} = "
                     f"{toml_value(value)}")
    text = "\n".join(lines) + "\n"
    _check(_show(tmp_path, text))


@FUZZ
@given(text=st.text(max_size=200))
def test_any_text_is_accepted_or_refused_cleanly(tmp_path, text):
    _check(_show(tmp_path, text), ["cell.toml", "configuration"])


ENV_PATHS = [p for p in PATHS if not p.startswith(("impairments.", "control.zones.zones."))]


@FUZZ
@given(path=st.sampled_from(ENV_PATHS), value=SCALARS,
       extra=st.sampled_from(["", "__x", "__"]))
def test_environment_values_are_accepted_or_named(tmp_path, path, value, extra):
    key = "TELEOP__" + "__".join(path.upper().split(".")) + extra.upper()
    text = toml_value(value) if not isinstance(value, str) else value
    if "\x00" in text:
        return  # not an environment variable
    result = CliRunner().invoke(app, ["config", "show"], env={key: text})
    _check(result, _named(path) + [key])


ARGS = st.fixed_dictionaries({}, optional={
    "--motion": st.one_of(st.sampled_from(["demo", "free_space", "nosuch", "a/b", "", "*"]),
                          st.text(max_size=8)),
    "--orientation": st.one_of(st.sampled_from(["euler_params", "euler_zyz", "quat"]),
                               st.text(max_size=6)),
    "--delay-ticks": st.one_of(st.sampled_from(["1", "0", "-3", "1e3", "inf", str(10**12),
                                                "60001", "abc"]),
                               st.integers(-5, 70_000).map(str)),
})


@settings(max_examples=25, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(args=ARGS)
def test_sim_arguments_are_run_or_refused_cleanly(tmp_path, args):
    """``teleop sim`` with random flags: a valid set runs (3 ticks; exit 1 if a metric is
    out of bounds, as in ``teleop demo``), any other is refused naming the flag or its
    field."""
    argv = ["sim"] + [x for flag, value in args.items() for x in (flag, value)]
    result = CliRunner().invoke(app, argv, env={"TELEOP__RUN__MAX_TICKS": "3"})
    fields = {"--motion": "run.motion", "--orientation": "control.orientation",
              "--delay-ticks": "delay"}
    _check(result, [n for flag in args for n in (flag, fields[flag])], ran=True)


@settings(max_examples=15, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(motion=st.one_of(st.sampled_from(["nosuch", "a/b", "", "demo "]), st.text(max_size=8)),
       clock=st.sampled_from([None, "sim", "wall", ""]))
def test_demo_refuses_an_unknown_motion_or_clock_before_starting(motion, clock):
    from sim_hw.motions import MOTIONS

    if motion in MOTIONS and clock in (None, "sim"):
        return  # a valid demo: a real run, not this test's business
    argv = ["demo", "--no-record", "--motion", motion] + ([] if clock is None
                                                            else ["--clock", clock])
    result = CliRunner().invoke(app, argv, env={})
    _check(result, ["--motion", "--clock"])
    assert result.exit_code == 2
    if motion not in MOTIONS:  # the flag's choices, every motion named
        assert all(name in result.output for name in MOTIONS), result.output


@pytest.mark.parametrize("argv", [
    ["demo", "--motion", "nosuch"], ["sim", "--motion", "nosuch"],
    ["up", "--motion", "nosuch"],
])
def test_an_unknown_motion_lists_the_names(argv):
    from sim_hw.motions import MOTIONS

    result = CliRunner().invoke(app, argv, env={})
    assert result.exit_code == 2
    assert "'nosuch' is not one of" in result.output
    assert all(f"'{name}'" in result.output for name in MOTIONS), result.output


def test_an_unknown_motion_in_the_config_lists_the_names():
    result = CliRunner().invoke(app, ["sim", "--set", "run.motion=nosuch"], env={})
    assert result.exit_code == 2
    assert "run.motion: unknown motion 'nosuch'; known: [" in result.output


def test_the_old_run_scenario_field_is_refused_naming_the_new_one():
    result = CliRunner().invoke(app, ["sim", "--set", "run.scenario=demo"], env={})
    assert result.exit_code == 2
    assert "run.scenario is now run.motion" in result.output, result.output
