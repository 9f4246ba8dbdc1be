"""The configuration of one cell (a master/slave pair) and how it is loaded.

One pydantic model composes the sections every service reads: controllers, workspace mapping,
safety machine, both simulated sites, the run (scenario, clock, rate, delay) and the
transport. Loaded from a TOML file, then overridden by environment variables
(``TELEOP__RUN__DELAY_TICKS=5``: double underscore between section and field) and CLI flags.
Unknown fields are errors, and every error names its field.
"""

from __future__ import annotations

import json
import os
import tomllib
from pathlib import Path
from typing import Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    PositiveFloat,
    PositiveInt,
    ValidationError,
    field_validator,
    model_validator,
)

from services.faults import Impairment
from services.recorder.sink_config import SinkConfig
from services.transport import ZenohConfig
from sim_hw.master_site import MasterSiteConfig
from sim_hw.slave_site import SlaveSiteConfig
from teleop_core.control.config import ControlConfig
from teleop_core.mapping import MappingConfig
from teleop_core.safety.state_machine import SafetyConfig

__all__ = ["CellConfig", "ConfigError", "RecorderConfig", "RunConfig", "load_config"]

ENV_PREFIX = "TELEOP__"


class ConfigError(ValueError):
    """A configuration that cannot be used; the message names the field."""


class RunConfig(BaseModel):
    """What to run: the operator scenario, the clock, the rate and the cross-site delay."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    scenario: str = "demo"
    clock: Literal["sim", "realtime"] = "sim"
    rate_hz: PositiveFloat = 1000.0
    delay_ticks: PositiveInt = 1
    max_ticks: PositiveInt | None = None
    #: Lockstep: how long a loop waits for a message of the current tick from a live peer
    #: before it proceeds without it (a frozen process); never reached in a healthy run.
    lockstep_timeout_s: PositiveFloat = 5.0
    #: How long services wait for the others' presence before tick 0.
    startup_timeout_s: PositiveFloat = 30.0
    #: Realtime: the hardware applies its safe command when the newest torque command is
    #: older than this many ticks.
    hw_watchdog_ticks: PositiveInt = 20
    #: Realtime: SCHED_FIFO priority of the hardware loops, the controllers one below
    #: (None: normal scheduling); refused without the privilege, with a warning
    #: (services/procs/realtime.py).
    realtime_priority: int | None = Field(default=50, ge=2, le=99)
    #: Realtime: hold /dev/cpu_dma_latency at this many µs while the loop runs (0: idle
    #: CPUs poll instead of halting; None: no request).
    cpu_dma_latency_us: int | None = Field(default=0, ge=0)
    #: Realtime: "by_site" (a site's two processes on one CPU), or CPUs per service, e.g.
    #: {"master-hw": [0], "master": [0]}, or None (any CPU).
    cpu_affinity: Literal["by_site"] | dict[str, list[int]] | None = "by_site"

    @field_validator("cpu_affinity")
    @classmethod
    def _affinity(cls, value):
        from services.procs import EXTRA_SERVICES, SERVICES

        if value is None or value == "by_site":
            return value
        for name, cpus in value.items():
            if name not in SERVICES + EXTRA_SERVICES:
                raise ValueError(f"unknown service {name!r}; known: {SERVICES + EXTRA_SERVICES}")
            if not cpus or any(c < 0 for c in cpus):
                raise ValueError(f"{name}: a non-empty list of CPU numbers >= 0, got {cpus}")
        return value


class RecorderConfig(BaseModel):
    """The recorder service: Rerun sinks and the recording id shared by a run's processes."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    sinks: SinkConfig = Field(default_factory=SinkConfig)
    recording_id: str | None = None
    batch_ticks: PositiveInt = 500
    #: Where the recorder takes the telemetry from: ``"direct"``, the services' own
    #: ``<side>/telemetry/<service>`` keys (a recorder on its own, e.g. ``teleop up``), or
    #: ``"relay"``, the copy the orchestrator of ``run_cell`` re-publishes on
    #: ``system/telemetry/relay/all``, so that each loop sends every batch once
    #: (a second direct consumer cost the controllers 40-70 % more missed periods).
    telemetry: Literal["direct", "relay"] = "direct"


class CellConfig(BaseModel):
    """Everything one cell's services are configured by."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    cell: str = "cell0"
    run: RunConfig = Field(default_factory=RunConfig)
    control: ControlConfig = Field(default_factory=ControlConfig)
    mapping: MappingConfig = Field(default_factory=MappingConfig)
    safety: SafetyConfig = Field(default_factory=SafetyConfig)
    master_site: MasterSiteConfig = Field(default_factory=MasterSiteConfig)
    slave_site: SlaveSiteConfig = Field(default_factory=SlaveSiteConfig)
    transport: ZenohConfig = Field(default_factory=ZenohConfig)
    recorder: RecorderConfig = Field(default_factory=RecorderConfig)

    @model_validator(mode="after")
    def _one_cell_name(self) -> CellConfig:
        """``cell`` names the cell everywhere: the transport's key space follows it."""
        if self.transport.cell == self.cell:
            return self
        if "cell" in self.transport.model_fields_set:
            raise ValueError(
                f"transport.cell: {self.transport.cell!r} differs from cell {self.cell!r}"
            )
        transport = self.transport.model_copy(update={"cell": self.cell})
        return self.model_copy(update={"transport": transport})

    @model_validator(mode="after")
    def _one_rate(self) -> CellConfig:
        """The loops' rate and both sites' control periods must agree."""
        period = 1.0 / self.run.rate_hz
        for site in ("master_site", "slave_site"):
            got = getattr(self, site).physics.control_period_s
            if abs(got - period) > 1e-12:
                raise ValueError(
                    f"{site}.physics.control_period_s: {got} s does not match run.rate_hz "
                    f"= {self.run.rate_hz} Hz"
                )
        return self
    impairments: list[Impairment] = []


def _set_path(data: dict[str, Any], path: list[str], value: Any) -> None:
    for key in path[:-1]:
        data = data.setdefault(key, {})
    data[path[-1]] = value


def _parse_scalar(text: str) -> Any:
    """An override value as TOML would read it (numbers, booleans, arrays), else a string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def load_config(
    path: str | Path | None = None,
    overrides: dict[str, Any] | None = None,
    environ: dict[str, str] | None = None,
) -> CellConfig:
    """File (TOML, or JSON for ``*.json``), then ``TELEOP__SECTION__FIELD`` environment
    variables, then ``overrides``
    (dotted keys such as ``"run.delay_ticks"``). Raises :class:`ConfigError` naming the field."""
    data: dict[str, Any] = {}
    if path is not None:
        try:
            text = Path(path).read_text()
            data = json.loads(text) if str(path).endswith(".json") else tomllib.loads(text)
        except (OSError, ValueError) as exc:
            raise ConfigError(f"{path}: {exc}") from None
    env = os.environ if environ is None else environ
    for key, text in sorted(env.items()):
        if key.startswith(ENV_PREFIX):
            _set_path(data, key[len(ENV_PREFIX):].lower().split("__"), _parse_scalar(text))
    for dotted, value in (overrides or {}).items():
        _set_path(data, dotted.split("."), value)
    try:
        return CellConfig.model_validate(data)
    except ValidationError as exc:
        lines = [f"{'.'.join(str(p) for p in err['loc'])}: {err['msg']}" for err in exc.errors()]
        raise ConfigError("invalid configuration:\n  " + "\n  ".join(lines)) from None
