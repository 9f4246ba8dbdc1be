"""What assertions read: the records, the run, the summary and the timeline's events.

An event is a timeline entry seen as an interval of ticks. Network impairments have the
interval they were configured with. A kill starts at its tick and never ends; a restart
ends at the first tick the restarted service reported (a controller: its first row after
the gap; a hardware service: the other site's progress when it was spawned, ±100 ticks);
a freeze ends when SIGCONT was sent (the other site's progress then, ±100 ticks).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from services.faults.process import CLOCK_OF, ProcessFault

__all__ = ["Event", "RunContext"]

#: A field that is never all-zero in a row the service filled (unit quaternions).
_ROW_MARK = {"master": "eps_m", "slave": "eps_s"}


@dataclass(frozen=True)
class Event:
    label: str
    start: int
    end: int | None


@dataclass
class RunContext:
    scenario: object  # services.scenario.model.Scenario
    config: object  # teleop_config.cell.CellConfig
    run: object  # services.orchestrator.CellRun
    summary: dict
    fault_log: list[dict] = field(default_factory=list)

    @property
    def records(self):
        return self.run.records

    @property
    def n(self) -> int:
        return self.run.records.n

    @property
    def rate_hz(self) -> float:
        return self.config.run.rate_hz

    def transitions(self, side: str) -> list[tuple[int, str]]:
        return [(t.tick, t.change) for t in self.records.transitions if t.side == side]

    def filled(self, service: str) -> np.ndarray:
        """Ticks on which ``service`` reported a row (controllers only; others: all)."""
        mark = _ROW_MARK.get(service)
        if mark is None:
            return np.ones(self.n, dtype=bool)
        return np.any(self.records[mark] != 0.0, axis=1)

    def event(self, label: str) -> Event:
        for entry in self.scenario.timeline:
            if entry.label == label:
                return self._event(entry)
        raise KeyError(label)

    def _event(self, entry) -> Event:
        if not isinstance(entry, ProcessFault):
            start, end = entry.interval(self.rate_hz)
            return Event(entry.label, start, end)
        start = entry.at(self.rate_hz)
        if entry.kind == "kill":
            return Event(entry.label, start, None)
        log = next((e for e in self.fault_log if e.get("fault") == entry.label), {})
        clock = CLOCK_OF[entry.service]
        if entry.kind == "restart" and entry.service in _ROW_MARK:
            rows = np.nonzero(self.filled(entry.service)[start:])[0]
            return Event(entry.label, start, start + int(rows[0]) if rows.size else None)
        key = "restarted_progress" if entry.kind == "restart" else "continued_progress"
        progress = log.get(key, {}).get(clock)
        return Event(entry.label, start, None if progress is None else max(progress, start))
