"""Scenario files: scripted fault and latency injection runs with assertions.

``load_scenario(FILE|NAME)`` parses and validates a TOML scenario (:mod:`.model`);
``run_scenario(...)`` runs it with real processes and evaluates its assertions
(:mod:`.runner`); the library lives in ``services/scenario/library/*.toml``; the CLI is
``teleop scenario run|list|show`` (:mod:`.cli`). docs/faults.md is the user's guide.
"""

from services.scenario.model import Scenario, ScenarioError, library_names, load_scenario
from services.scenario.runner import ScenarioResult, run_scenario, write_result

__all__ = [
    "Scenario",
    "ScenarioError",
    "ScenarioResult",
    "library_names",
    "load_scenario",
    "run_scenario",
    "write_result",
]
