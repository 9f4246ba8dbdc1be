"""Shared set-up of the tests.

``requires_system(reason)``: a module (``pytestmark``) or test that needs a system package
(chromium, iproute2 and namespaces) gives the reason it cannot run here, or ``None``. It is
skipped with that reason (``-ra`` prints it) — unless the environment variable ``CI`` is
set, where it fails: ``.ci/run`` installs the packages (``.ci/system-packages``), so a
missing one there is a broken CI, not a machine without it.
"""

from __future__ import annotations

import os

import pytest


def under_ci() -> bool:
    return os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no")


def pytest_configure(config) -> None:
    config.addinivalue_line(
        "markers", "requires_system(reason): skip with reason (fail under CI) unless None")


@pytest.fixture(autouse=True, scope="module")
def _requires_system(request):
    """Module scope, so that it runs before the module's own fixtures (which would start
    the missing program)."""
    for marker in request.node.iter_markers("requires_system"):
        reason = marker.args[0] if marker.args else None
        if reason:
            if under_ci():
                pytest.fail(f"{reason} (CI is set: .ci/system-packages --test installs it)",
                            pytrace=False)
            pytest.skip(f"{reason} (as root: sh .ci/system-packages --test)")
