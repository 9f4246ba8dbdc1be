"""The scenario file: a TOML description of one scripted fault-injection run.

::

    name = "blackout_contact"           # [a-z0-9_]+
    description = "..."
    motion = "wall_contact"             # the operator's motion, a sim_hw.motions name
    clock = "sim"                       # or "realtime"
    max_ticks = 5000                    # or duration_s; neither: the motion's length
    seed = 1                            # default seed of the timeline's network impairments

    [config]                            # CellConfig overrides, dotted keys
    "safety.stale_ticks" = 20

    [[timeline]]                        # services.faults: impairments and process faults
    kind = "blackout"
    name = "cut"
    stream = "master/pose"
    start_tick = 3500
    end_tick = 4000

    [[assert]]                          # services.scenario.assertions
    kind = "hold_within"
    event = "cut"
    ticks = 25

Errors name the file and the field (``blackout.toml: timeline.0.blackout.end_tick: ...``).
"""

from __future__ import annotations

import tomllib
import uuid
from importlib import resources
from pathlib import Path
from typing import Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    PositiveFloat,
    PositiveInt,
    ValidationError,
    model_validator,
)

from services.faults.process import ProcessFault
from services.scenario.assertions import Assertion
from sim_hw.motions import MOTIONS
from teleop_config.cell import CellConfig, ConfigError, load_config
from teleop_config.faults.impairment import Impairment

__all__ = ["Scenario", "ScenarioError", "library_names", "load_scenario", "resolve"]


class ScenarioError(ValueError):
    """A scenario that cannot be used; the message names the file and the field."""


class Scenario(BaseModel):
    """One scenario file (see the module docstring)."""

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)

    name: str = Field(pattern=r"^[a-z0-9_]+$", max_length=64)
    description: str = ""
    #: The operator's motion (sim_hw.motions); the key was ``operator`` before.
    motion: str
    clock: Literal["sim", "realtime"] = "sim"
    max_ticks: PositiveInt | None = None
    duration_s: PositiveFloat | None = None
    seed: int = Field(default=0, ge=0, lt=1 << 63)
    config: dict[str, Any] = Field(default_factory=dict)
    timeline: list[Impairment] = Field(default_factory=list)
    assertions: list[Assertion] = Field(default_factory=list, alias="assert")
    timeout_s: PositiveFloat = 600.0

    @model_validator(mode="before")
    @classmethod
    def _renamed(cls, data):
        if isinstance(data, dict) and "operator" in data:
            raise ValueError(f"operator: renamed to motion (the operator's motion, e.g. "
                             f"motion = {data['operator']!r})")
        return data

    @model_validator(mode="before")
    @classmethod
    def _seed_timeline(cls, data):
        """Network impairments without their own ``seed`` take the scenario's."""
        if isinstance(data, dict) and isinstance(data.get("timeline"), list):
            seed = data.get("seed", 0)
            data = dict(data, timeline=[
                dict(e, seed=seed) if isinstance(e, dict) and "stream" in e and "seed" not in e
                else e for e in data["timeline"]
            ])
        return data

    @model_validator(mode="after")
    def _check(self):
        if self.motion not in MOTIONS:
            raise ValueError(f"motion: unknown {self.motion!r}; known: {sorted(MOTIONS)}")
        if self.max_ticks is not None and self.duration_s is not None:
            raise ValueError("max_ticks, duration_s: give one of them, not both")
        reserved = {"impairments", "run.motion", "run.clock", "run.max_ticks"}
        clash = sorted(reserved & set(self.config))
        if clash:
            raise ValueError(f"config: {clash} are set by the scenario's own fields")
        labels = [e.label for e in self.timeline]
        dupes = sorted({x for x in labels if labels.count(x) > 1})
        for a in self.assertions:
            event = getattr(a, "event", None)
            if event is not None and event not in labels:
                raise ValueError(f"assert: event {event!r} is not in the timeline {labels}")
            if event is not None and event in dupes:
                raise ValueError(f"assert: event {event!r} names several timeline entries; "
                                 f"give them distinct names")
        return self

    def with_clock(self, clock: str) -> Scenario:
        """The same scenario on another clock (``teleop scenario run --clock``): impairment
        ticks become milliseconds of wall time at the default 1 kHz
        (teleop_config.faults.timing)."""
        if clock not in ("sim", "realtime"):
            raise ScenarioError(f"clock: must be 'sim' or 'realtime', got {clock!r}")
        return self.model_copy(update={"clock": clock})

    def cell_config(self, prefix: str | None = None) -> CellConfig:
        """The cell's configuration: overrides, then the scenario's own fields, with a
        unique ``transport.prefix`` (unless the overrides set one)."""
        overrides = dict(self.config)
        rate = float(overrides.get("run.rate_hz", 1000.0))
        ticks = self.max_ticks
        if self.duration_s is not None:
            ticks = round(self.duration_s * rate)
        overrides.setdefault("transport.prefix", prefix or f"scn-{uuid.uuid4().hex[:10]}")
        overrides.update({
            "run.motion": self.motion,
            "run.clock": self.clock,
            "impairments": [e.model_dump(mode="json") for e in self.timeline],
        })
        if ticks is not None:
            overrides["run.max_ticks"] = ticks
        try:
            return load_config(overrides=overrides, environ={})
        except ConfigError as exc:
            raise ScenarioError(f"{self.name}: config: {exc}") from None

    @property
    def process_faults(self) -> list[ProcessFault]:
        return [e for e in self.timeline if isinstance(e, ProcessFault)]


def _library():
    return resources.files("services.scenario") / "library"


def library_names() -> list[str]:
    """The scenarios shipped in ``services/scenario/library/*.toml``."""
    return sorted(p.name[:-5] for p in _library().iterdir() if p.name.endswith(".toml"))


def resolve(name_or_path: str | Path) -> Path:
    """A scenario file: an existing path, or the name of a library scenario."""
    path = Path(name_or_path)
    if path.is_file():
        return path
    lib = _library() / f"{name_or_path}.toml"
    if lib.is_file():
        return Path(str(lib))
    known = f"known fault scenarios: {library_names()}"
    if str(name_or_path) in MOTIONS:  # the other word: a motion is what the hand does
        raise ScenarioError(f"{name_or_path} is a motion (the operator's script), not a fault "
                            f"scenario: teleop demo --motion {name_or_path}; {known}")
    raise ScenarioError(f"{name_or_path}: no such file and no library scenario of that name; "
                        f"{known}")


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Parse and validate a scenario file; :class:`ScenarioError` names file and field."""
    path = resolve(name_or_path)
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ScenarioError(f"{path.name}: {exc}") from None
    try:
        scenario = Scenario.model_validate(data)
    except ValidationError as exc:
        lines = [f"{'.'.join(str(p) for p in e['loc']) or 'scenario'}: {e['msg']}"
                 for e in exc.errors()]
        raise ScenarioError(f"{path.name}: invalid scenario:\n  " + "\n  ".join(lines)) from None
    try:
        scenario.cell_config()  # config overrides are validated too
    except ScenarioError as exc:
        raise ScenarioError(f"{path.name}: {exc}") from None
    return scenario
