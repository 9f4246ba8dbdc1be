"""Run a scenario: the cell's four services with the timeline, then the assertions.

``run_scenario(scenario)`` builds the cell configuration (overrides, operator, clock,
ticks, the timeline as ``impairments``, a unique transport prefix), starts the services
with :func:`services.orchestrator.run_cell` and the process-fault ``control`` hook,
builds the run summary and evaluates every assertion. ``in_process=True`` runs the cell
in this process instead (:mod:`services.scenario.in_process`: lockstep, network
impairments only; the same records and counts).

Recording: ``sinks`` are called with the :class:`ScenarioResult` after the run (its
``run.records``, ``config`` and ``summary``) — the place for a Rerun recording and a report.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass, field
from pathlib import Path

from services.faults.process import fault_control
from services.orchestrator import run_cell
from services.scenario.assertions import AssertionResult
from services.scenario.context import RunContext
from services.scenario.figures import figures
from services.scenario.in_process import run_in_process
from services.scenario.model import Scenario, ScenarioError, load_scenario
from teleop_config.cell import with_updates
from teleop_records.summary import build_summary

__all__ = ["ScenarioResult", "run_scenario", "write_result"]


@dataclass
class ScenarioResult:
    scenario: Scenario
    config: object
    run: object  # services.orchestrator.CellRun
    summary: dict
    assertions: list[AssertionResult]
    fault_log: list[dict] = field(default_factory=list)
    figures: dict = field(default_factory=dict)
    #: The timeline's entries in ticks: ``{"label", "start", "end"}`` (``end`` None: a kill).
    events: list[dict] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        return all(a.ok for a in self.assertions)

    def as_json(self) -> dict:
        """``{"scenario", "passed", "assertions": [...], "summary", "figures", "faults",
        "events", "wall_s"}``."""
        return {
            "scenario": self.scenario.name,
            "passed": self.passed,
            "assertions": [a.as_json() for a in self.assertions],
            "summary": self.summary,
            "figures": self.figures,
            "faults": self.fault_log,
            "events": self.events,
            "wall_s": round(self.run.wall_s, 2),
        }


def run_scenario(
    scenario: Scenario | str | Path,
    *,
    prefix: str | None = None,
    echo: Callable[[str], None] | None = None,
    on_progress: Callable[[int, int], None] | None = None,
    sinks: Iterable[Callable[[ScenarioResult], None]] = (),
    record_to: str | Path | None = None,
    in_process: bool = False,
) -> ScenarioResult:
    """Run ``scenario`` (a model, a file or a library name) and evaluate its assertions.

    ``record_to``: an .rrd path; the recorder service records the run there (the processes
    share one recording id). ``in_process``: the one-process loop instead of the services
    (no recording; a scenario it cannot run raises ``ScenarioError``).
    """
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    config = scenario.cell_config(prefix)
    if in_process and record_to is not None:
        raise ScenarioError("an in-process run records nothing: drop the recording")
    if record_to is not None:
        sinks_cfg = with_updates(config.recorder.sinks, rrd_path=str(record_to))
        recorder = with_updates(config.recorder, sinks=sinks_cfg,
                                recording_id=f"scenario-{scenario.name}")
        config = with_updates(config, recorder=recorder)
    log: list[dict] = []
    faults = scenario.process_faults
    control = fault_control(faults, config.run.rate_hz, log, scenario.timeout_s) if faults else None
    if in_process:
        run = run_in_process(config)
    else:
        run = run_cell(config, echo=echo, on_progress=on_progress, control=control,
                       timeout_s=scenario.timeout_s)
    loops = {name: final.get("loop", {}) for name, final in sorted(run.finals.items())}
    rejected = {name: final.get("rejected", {}) for name, final in sorted(run.finals.items())}
    summary = build_summary(run.records, config, loops, rejected)
    ctx = RunContext(scenario, config, run, summary, log)
    results = [a.evaluate_on(ctx) for a in scenario.assertions]
    events = [asdict(ctx.event(entry.label)) for entry in scenario.timeline]
    result = ScenarioResult(scenario, config, run, summary, results, log, figures(ctx),
                            events)
    for sink in sinks:
        sink(result)
    return result


def write_result(result: ScenarioResult, path: str | Path) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result.as_json(), indent=2, default=_jsonable) + "\n")


def _jsonable(value):
    try:
        return value.item()  # numpy scalars
    except AttributeError:
        return str(value)
