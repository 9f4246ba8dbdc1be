"""The one verdict of a run, as the report shows it.

* A **scenario run** (``teleop scenario run``): its assertions, nothing else. The demo's
  acceptance bounds (``teleop_records.summary.THRESHOLDS``) were set for the undisturbed demo and
  mean nothing under a blackout or a 500 ms delay, so the report shows them as n/a; the
  command's PASSED/FAILED and the report's verdict are the same.
* Any other run (``teleop demo``, ``teleop sim``, a recording): the demo bounds, which
  ``teleop demo`` and ``teleop sim`` exit non-zero on (``teleop_records.summary.check_thresholds``).

A scenario result is ``ScenarioResult.as_json()`` (``services/scenario/runner.py``); the
scenario command writes it beside the recording as :data:`SCENARIO_JSON`, where
``teleop report RUN_DIR`` finds it again.
"""

from __future__ import annotations

import json
from pathlib import Path

from teleop_records.summary import check_thresholds

__all__ = ["SCENARIO_JSON", "assertion_verdict", "find_scenario", "verdict"]

#: The scenario result beside a scenario run's recording.
SCENARIO_JSON = "scenario.json"


def assertion_verdict(a: dict) -> tuple[str, bool]:
    """(PASS | FAIL | XFAIL | XPASS | SKIP, whether it lets the scenario pass) of one
    assertion's JSON (``AssertionResult.as_json``)."""
    if a.get("skipped") is not None:
        return "SKIP", True
    known = a.get("known_failure") is not None
    mark = ("XPASS" if a["passed"] else "XFAIL") if known else (
        "PASS" if a["passed"] else "FAIL")
    return mark, bool(a["passed"]) != known


def find_scenario(rrd: str | Path) -> dict | None:
    """The scenario result beside ``rrd`` (:data:`SCENARIO_JSON`), if there is one."""
    path = Path(rrd).parent / SCENARIO_JSON
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) and "assertions" in data else None


def verdict(summary: dict, scenario: dict | None = None) -> dict:
    """``{"source": "scenario" | "demo bounds", "passed", "name", "items": [...]}``; items
    are ``{"verdict", "name", "value", "bound", "note"}`` (scenario: every assertion; demo
    bounds: the metrics beyond their bound)."""
    if scenario is not None:
        items = []
        passed = True
        for a in scenario["assertions"]:
            mark, ok = assertion_verdict(a)
            passed &= ok
            note = a.get("skipped") or a.get("known_failure") or ""
            items.append({"verdict": mark, "name": a["name"], "value": a.get("value"),
                          "bound": a.get("bound"), "note": note})
        return {"source": "scenario", "name": scenario.get("scenario"), "passed": passed,
                "items": items}
    failures = check_thresholds(summary)
    return {"source": "demo bounds", "name": summary.get("motion"), "passed": not failures,
            "items": [{"verdict": "FAIL", "name": f, "value": None, "bound": None, "note": ""}
                      for f in failures]}
