"""The configuration of one cell (a master/slave pair) and how it is loaded.

One pydantic model composes the sections every service reads: controllers, workspace mapping,
safety machine, both simulated sites, the run (motion, clock, rate, delay) and the
transport. Loaded from a TOML file, then overridden by environment variables
(``TELEOP__RUN__DELAY_TICKS=5``: double underscore between section and field) and CLI flags.
Unknown fields are errors, and every error names its field. Every number is finite and
within a bound that means something: this module's own fields say theirs where they are
declared, the sections of other packages are bounded by :mod:`teleop_config.bounds` over
the assembled config.

Derived configs (``with_updates``) are validated again: ``model_copy(update=...)`` would
skip every check.
"""

from __future__ import annotations

import json
import os
import re
import tomllib
from pathlib import Path
from typing import Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
    model_validator,
)

from sim_hw.master_site import MasterSiteConfig
from sim_hw.motions import MOTIONS
from sim_hw.slave_site import SlaveSiteConfig
from teleop_config import bounds as config_bounds
from teleop_config.bounds import MAX_RUN_TICKS, MAX_WAIT_S
from teleop_config.faults.impairment import Impairment
from teleop_config.names import EXTRA_SERVICES, SERVICES, validate_chunks
from teleop_config.sites import SitesConfig
from teleop_config.transport import ZenohConfig
from teleop_core.control.config import ControlConfig
from teleop_core.mapping import MappingConfig
from teleop_core.safety.state_machine import SafetyConfig
from teleop_records.sink_config import SinkConfig

__all__ = ["OFF", "CellConfig", "ConfigError", "RecorderConfig", "RunConfig", "load_config",
           "parse_sets",
           "with_updates"]

ENV_PREFIX = "TELEOP__"

#: What a TOML file or an environment variable writes for "none" where a field's ``None``
#: means something (TOML has no null): ``run.realtime_priority = "off"`` and so on.
OFF = "off"

#: The highest loop rate: a Python tick computes in ~100 µs, so beyond 10 kHz no loop keeps up.
MAX_RATE_HZ = 10_000.0
#: The lowest: below 10 Hz the sites' control period exceeds its bound (0.1 s).
MIN_RATE_HZ = 10.0
#: Longest timeout of a run: the scenario runner gives a whole run 600 s.
MAX_TIMEOUT_S = 600.0


class ConfigError(ValueError):
    """A configuration that cannot be used; the message names the field."""


def _off_to_none(value):
    """``"off"`` (any case) reads as ``None``: TOML and the environment cannot write null."""
    if isinstance(value, str) and value.strip().lower() in (OFF, "none"):
        return None
    return value


class RunConfig(BaseModel):
    """What to run: the operator's motion, the clock, the rate and the cross-site delay."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    #: The operator's motion, one of sim_hw.motions (the services would fail to start on
    #: another). Formerly ``run.scenario``: a config that still sets that is refused.
    motion: str = "demo"
    clock: Literal["sim", "realtime"] = "sim"
    #: Between 10 Hz (the sites' control period is at most 0.1 s) and 10 kHz (a Python tick
    #: takes ~100 µs of compute: no loop keeps up beyond). The one setting of the rate: both
    #: sites' ``physics.control_period_s`` follow it unless given. The defaults were tuned at
    #: 1000 Hz: the gains in ``control`` for that period, and every ``*_ticks`` field of
    #: ``safety`` and ``run`` counts ticks, i.e. another duration at another rate.
    rate_hz: float = Field(default=1000.0, ge=MIN_RATE_HZ, le=MAX_RATE_HZ)
    #: At most a minute of ticks (60 x rate_hz, checked below): a longer delay is no
    #: teleoperation, and the receivers would hold a minute of messages.
    delay_ticks: int = Field(default=1, ge=1, le=round(MAX_WAIT_S * MAX_RATE_HZ))
    #: Each controller sends its pose to the peer every this many ticks (1: every tick,
    #: the paper's coupling); both loops still run every tick, against the newest peer
    #: pose (a zero-order hold, which adds up to ``pose_period_ticks − 1`` ticks to the
    #: cross-site delay: the stability checks count it, docs/equations.md "Split rate").
    #: Both sites must agree. At most half of ``safety.stale_ticks`` (checked below): one
    #: lost pose must never trip the watchdog.
    pose_period_ticks: int = Field(default=1, ge=1, le=100)
    #: At most an hour at 1 kHz: the orchestrator and the reference loop hold the run's
    #: records in memory (~750 bytes a tick, 2.7 GB). None: the operator script's length.
    max_ticks: int | None = Field(default=None, ge=1, le=MAX_RUN_TICKS)
    #: Lockstep: how long a loop waits for a message of the current tick from a live peer
    #: before it proceeds without it (a frozen process); never reached in a healthy run.
    #: At most 600 s, the scenario runner's timeout of a whole run.
    lockstep_timeout_s: float = Field(default=5.0, gt=0.0, le=MAX_TIMEOUT_S)
    #: How long services wait for the others' presence before tick 0 (at most 600 s, the
    #: scenario runner's timeout of a whole run).
    startup_timeout_s: float = Field(default=30.0, gt=0.0, le=MAX_TIMEOUT_S)
    #: Realtime: the hardware applies its safe command when the newest torque command is
    #: older than this many ticks. At most a second of ticks (rate_hz, checked below): a
    #: lost controller's last torque acting for longer is no watchdog.
    hw_watchdog_ticks: int = Field(default=20, ge=1, le=round(MAX_RATE_HZ))
    #: The emergency stop is cleared only while both arms' largest joint speed is below
    #: this (rad/s; services/procs/estop.py). Above 1 rad/s an arm is plainly moving.
    estop_rest_speed_rad_per_s: float = Field(default=0.05, gt=0.0, le=1.0)
    #: Realtime: SCHED_FIFO priority (2-99) of the hardware loops, the controllers one below;
    #: ``"off"`` or ``0`` (None in Python or JSON): normal scheduling. Refused without the
    #: privilege, with a warning (services/procs/realtime.py).
    realtime_priority: int | None = Field(default=50, ge=2, le=99)
    #: Realtime: hold /dev/cpu_dma_latency at this many µs while the loop runs (0: idle
    #: CPUs poll instead of halting; ``"off"``/None: no request). At most 10 ms: the deepest
    #: idle states exit in well under that, so a larger request changes nothing.
    cpu_dma_latency_us: int | None = Field(default=0, ge=0, le=10_000)
    #: Realtime: "by_site" (a site's two processes on one CPU), or CPUs per service, e.g.
    #: {"master-hw": [0], "master": [0]} (CPU numbers below 1024, the kernel's CPU_SETSIZE),
    #: or ``"off"``/None (any CPU).
    cpu_affinity: Literal["by_site"] | dict[str, list[int]] | None = "by_site"

    @field_validator("realtime_priority", mode="before")
    @classmethod
    def _priority_off(cls, value):
        value = _off_to_none(value)
        return None if value == 0 and not isinstance(value, bool) else value

    @field_validator("cpu_dma_latency_us", "cpu_affinity", mode="before")
    @classmethod
    def _off(cls, value):
        return _off_to_none(value)

    @model_validator(mode="before")
    @classmethod
    def _renamed(cls, data):
        if isinstance(data, dict) and "scenario" in data:
            raise ValueError(f"run.scenario is now run.motion (the operator's motion, e.g. "
                             f"motion = {data['scenario']!r}); a fault scenario is run "
                             f"with teleop scenario run NAME")
        return data

    @field_validator("motion")
    @classmethod
    def _known_motion(cls, value: str) -> str:
        if value not in MOTIONS:
            raise ValueError(f"unknown motion {value!r}; known: {sorted(MOTIONS)}")
        return value

    @field_validator("cpu_affinity")
    @classmethod
    def _affinity(cls, value):
        if value is None or value == "by_site":
            return value
        for name, cpus in value.items():
            if name not in SERVICES + EXTRA_SERVICES:
                raise ValueError(f"unknown service {name!r}; known: {SERVICES + EXTRA_SERVICES}")
            if not cpus or any(c < 0 or c >= MAX_CPUS for c in cpus):
                raise ValueError(f"{name}: a non-empty list of CPU numbers 0..{MAX_CPUS - 1}, "
                                 f"got {cpus}")
        return value

    @model_validator(mode="after")
    def _ticks_per_rate(self) -> RunConfig:
        """Bounds in seconds of the fields counted in ticks."""
        minute, second = MAX_WAIT_S * self.rate_hz, self.rate_hz
        if self.delay_ticks > minute:
            raise ValueError(f"delay_ticks: {self.delay_ticks} is more than a minute of "
                             f"ticks ({minute:g} at {self.rate_hz:g} Hz): no teleoperation")
        if self.hw_watchdog_ticks > second:
            raise ValueError(f"hw_watchdog_ticks: {self.hw_watchdog_ticks} is more than a "
                             f"second of ticks ({second:g} at {self.rate_hz:g} Hz)")
        return self


#: CPU numbers are below the kernel's CPU_SETSIZE.
MAX_CPUS = 1024


class RecorderConfig(BaseModel):
    """The recorder service: Rerun sinks and the recording id shared by a run's processes."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    sinks: SinkConfig = Field(default_factory=SinkConfig)
    #: Rerun's recording id: printable, no whitespace, at most 128 characters (it names
    #: the recording in the viewer and in file names).
    recording_id: str | None = Field(default=None, min_length=1, max_length=128,
                                     pattern=r"^[^\s\x00-\x1f]+$")
    #: Ticks the recorder logs at once: at most a minute of ticks at 1 kHz (it holds them).
    batch_ticks: int = Field(default=500, ge=1, le=60_000)
    #: Where the recorder takes the telemetry from: ``"direct"``, the services' own
    #: ``<side>/telemetry/<service>`` keys (a recorder on its own, e.g. ``teleop up``), or
    #: ``"relay"``, the copy the orchestrator of ``run_cell`` re-publishes on
    #: ``system/telemetry/relay/all``, so that each loop sends every batch once (a second
    #: direct consumer costs the controllers missed periods: docs/recording.md).
    telemetry: Literal["direct", "relay"] = "direct"
    #: The cells one recorder records, each into a recording of its own (id
    #: ``<recording_id>-<cell>``, file ``<rrd dir>/<cell>/<rrd name>``: services/procs/
    #: recorder_cells.py). Empty: the config's own ``cell`` alone, id and file as given. At
    #: most 16: the recorder holds each cell's run in memory (~750 bytes a tick).
    cells: list[str] = Field(default_factory=list, max_length=16)

    @field_validator("cells")
    @classmethod
    def _cells(cls, value: list[str]) -> list[str]:
        for i, cell in enumerate(value):
            validate_chunks("cells", cell, single=True)
            if len(cell) > 64:
                raise ValueError(f"cells: {cell[:20]!r}... is longer than 64 characters")
            if cell in value[:i]:
                raise ValueError(f"cells: {cell!r} is listed twice")
        return value

    @model_validator(mode="after")
    def _one_web_viewer(self) -> RecorderConfig:
        if self.cells and self.sinks.web:
            raise ValueError("cells: the web viewer sink (sinks.web) serves one cell's "
                             "recording; record several cells with rrd_path or spawn")
        return self


class CellConfig(BaseModel):
    """Everything one cell's services are configured by."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    #: The cell's name, one chunk of every key expression (no '/', '*', '$', '#', '?' or
    #: whitespace; at most 64 characters).
    cell: str = Field(default="cell0", max_length=64)
    run: RunConfig = Field(default_factory=RunConfig)
    control: ControlConfig = Field(default_factory=ControlConfig)
    mapping: MappingConfig = Field(default_factory=MappingConfig)
    safety: SafetyConfig = Field(default_factory=SafetyConfig)
    master_site: MasterSiteConfig = Field(default_factory=MasterSiteConfig)
    slave_site: SlaveSiteConfig = Field(default_factory=SlaveSiteConfig)
    transport: ZenohConfig = Field(default_factory=ZenohConfig)
    recorder: RecorderConfig = Field(default_factory=RecorderConfig)
    #: The two sites' routers (``teleop up --site``; teleop_config.sites).
    sites: SitesConfig = Field(default_factory=SitesConfig)
    #: Network impairments and process faults (services.faults; bounded by
    #: teleop_config.bounds: ticks within the longest run, delays within a minute).
    impairments: list[Impairment] = Field(default_factory=list)

    @field_validator("cell")
    @classmethod
    def _cell(cls, value: str) -> str:
        return validate_chunks("cell", value, single=True)

    @model_validator(mode="after")
    def _one_cell_name(self) -> CellConfig:
        """``cell`` names the cell everywhere: the transport's key space follows it."""
        if self.transport.cell == self.cell:
            return self
        if "cell" in self.transport.model_fields_set:
            raise ValueError(
                f"transport.cell: {self.transport.cell!r} differs from cell {self.cell!r}"
            )
        transport = with_updates(self.transport, cell=self.cell)
        return self.model_copy(update={"transport": transport})

    @model_validator(mode="before")
    @classmethod
    def _rate_sets_the_periods(cls, data: Any) -> Any:
        """``run.rate_hz`` is the one setting of the rate: a site whose
        ``physics.control_period_s`` is not given gets ``1 / rate_hz`` (and a physics step
        no longer than that period, when its ``physics_step_s`` is not given either)."""
        if not isinstance(data, dict):
            return data
        run = data.get("run")
        rate = run.get("rate_hz") if isinstance(run, dict) else getattr(run, "rate_hz", None)
        if not isinstance(rate, int | float) or isinstance(rate, bool) or not rate > 0:
            return data  # absent (the 1 kHz defaults agree) or invalid (RunConfig says so)
        period = 1.0 / rate
        data = dict(data)
        for site in ("master_site", "slave_site"):
            section = data.get(site, {})
            if not isinstance(section, dict):
                continue
            physics = section.get("physics", {})
            if not isinstance(physics, dict) or "control_period_s" in physics:
                continue
            physics = {**physics, "control_period_s": period}
            if "physics_step_s" not in physics and period < 0.001:
                physics["physics_step_s"] = period
            data[site] = {**section, "physics": physics}
        return data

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

    @model_validator(mode="after")
    def _pose_rate(self) -> CellConfig:
        """A pose every ``run.pose_period_ticks``: two periods within the watchdog."""
        period, stale = self.run.pose_period_ticks, self.safety.stale_ticks
        if 2 * period > stale:
            raise ValueError(
                f"run.pose_period_ticks: {period} is more than half of safety.stale_ticks "
                f"({stale}): one lost pose would trip the watchdog"
            )
        return self

    @model_validator(mode="after")
    def _bounded(self) -> CellConfig:
        """Every float finite, every field of the other packages' sections within its
        bound (teleop_config.bounds)."""
        problems = config_bounds.check(self)
        if problems:
            raise ValueError("\n".join(problems))
        return self


def with_updates(model: BaseModel, **update: Any) -> BaseModel:
    """``model`` with ``update`` applied, validated again (unlike ``model_copy(update=)``,
    which checks nothing): raises pydantic's ``ValidationError``. The fields ``model`` had
    set stay set, so defaults that follow other fields (``transport.cell``) still do."""
    data = {name: getattr(model, name) for name in model.model_fields_set}
    data.update(update)
    return type(model).model_validate(data)


def _set_path(data: dict[str, Any], path: list[str], value: Any, source: str) -> None:
    for i, key in enumerate(path[:-1]):
        data = data.setdefault(key, {})
        if not isinstance(data, dict):
            where = ".".join(path[:i + 1])
            raise ConfigError(f"invalid configuration:\n  {where}: {source} sets a field "
                              f"inside it, but it is not a section (got {data!r})")
    data[path[-1]] = value


def parse_sets(items: list[str]) -> dict[str, Any]:
    """``["run.rate_hz=500", ...]`` (the ``--set`` flags) as overrides for
    :func:`load_config`; values as TOML reads them. :class:`ConfigError` for an item
    without ``=`` or without a field."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key or any(not part for part in key.split(".")):
            raise ConfigError(f"--set {item!r}: expected SECTION.FIELD=VALUE, "
                              f"e.g. run.rate_hz=500")
        out[key] = _parse_scalar(text.strip())
    return out


def _parse_scalar(text: str) -> Any:
    """An override value as TOML would read it (numbers, booleans, arrays), else a string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def _error_lines(exc: ValidationError) -> list[str]:
    """One ``field.path: message`` line per error (a model-wide check names its fields in
    its message)."""
    lines = []
    for err in exc.errors():
        loc = [str(p) for p in err["loc"]]
        for line in err["msg"].removeprefix("Value error, ").splitlines():
            named = _NAMED.match(line)
            if named is None:
                path, text = loc, line
            else:  # "field: ..." from a validator: relative to loc unless it is loc's own
                head, text = named["path"].split("."), named["text"]
                path = loc if loc and head == loc[-1:] else loc + head
            lines.append(f"{'.'.join(path)}: {text}" if path else text)
    return lines


_NAMED = re.compile(r"^(?P<path>[A-Za-z_][\w]*(\.[\w]+)*): (?P<text>.*)$")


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
        if not isinstance(data, dict):
            raise ConfigError(f"{path}: expected a table of sections, got {type(data).__name__}")
    env = os.environ if environ is None else environ
    for key, text in sorted(env.items()):
        if key.startswith(ENV_PREFIX):
            _set_path(data, key[len(ENV_PREFIX):].lower().split("__"), _parse_scalar(text), key)
    for dotted, value in (overrides or {}).items():
        _set_path(data, dotted.split("."), value, dotted)
    try:
        return CellConfig.model_validate(data)
    except ValidationError as exc:
        raise ConfigError("invalid configuration:\n  " + "\n  ".join(_error_lines(exc))) from None
