"""Shared set-up of the tests (all tiers: tests/core, tests/sim, tests/services, tests/system).

``requires_system(reason)``: a module (``pytestmark``) or test that needs a system package
(chromium, iproute2 and namespaces, a container engine) gives the reason it cannot run
here, or ``None``; or ``requires_system(probe=f)``, a function returning that reason, called
once per session when the first test that needs it is about to run (so that collecting the
suite never probes the system, and a probe that raises is a reason, not a collection
error). It is skipped with that reason (``-ra`` prints it) — unless the environment variable
``CI`` is set, where it fails: ``.ci/run`` installs the packages (``.ci/system-packages``),
so a missing one there is a broken CI, not a machine without it.

``reference_records``: the records of the one-process reference loop for a config, computed
once per session for each config (the transport's key prefix aside, which the loop never
reads): tests that compare a networked run with the same reference share it.
"""

from __future__ import annotations

import os
from collections.abc import Callable

import pytest


def under_ci() -> bool:
    return os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no")


def pytest_configure(config) -> None:
    config.addinivalue_line(
        "markers", "requires_system(reason=None, probe=None): skip with reason, or with what "
                   "probe() returns when a test needs it (fail under CI), unless None")


_PROBED: dict[Callable[[], str | None], str | None] = {}


def _reason(reason) -> str | None:
    if not callable(reason):
        return reason
    if reason not in _PROBED:
        try:
            _PROBED[reason] = reason()
        except Exception as exc:  # a failing probe is why the test cannot run
            _PROBED[reason] = f"{reason.__name__}() failed: {exc!r}"
    return _PROBED[reason]


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item) -> None:
    """Before any fixture of the test (a module's fixtures would start the missing
    program)."""
    for marker in item.iter_markers("requires_system"):
        reason = _reason(marker.kwargs.get("probe", marker.args[0] if marker.args else None))
        if reason:
            if under_ci():
                pytest.fail(f"{reason} (CI is set: .ci/system-packages --test installs it)",
                            pytrace=False)
            pytest.skip(f"{reason} (as root: sh .ci/system-packages --test)")


@pytest.fixture(scope="session")
def reference_records():
    """``reference_records(config)``: ``run_reference(config).records``, once per config."""
    from services.local import run_reference

    cache: dict[str, object] = {}

    def records(config):
        transport = config.transport.model_copy(update={"prefix": ""})
        key = config.model_copy(update={"transport": transport}).model_dump_json()
        if key not in cache:
            cache[key] = run_reference(config).records
        return cache[key]

    return records
