"""Several cells (master/slave pairs) sharing one Zenoh network and one router.

Cells ``cell0``, ``cell1``, ... differ only in their cell name, which is both the second
chunk of every key (``<prefix>/<cell>/...``) and the first part of every sender id
(``<cell>/<service>``). No cell subscribes to another's keys, so no stream crosses between
them; if one did, its messages would be rejected as ``wrong_sender`` and counted.

``run_cells(config, n)`` starts one router on a free loopback port, the four services of each
cell as clients of it, and one collector session (in this process) that assembles each
cell's records from its telemetry. With ``recorder=True`` one recorder process records every
cell (``recorder.cells``), each into its own recording (services/procs/recorder_cells.py).
"""

from __future__ import annotations

import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from services.deployment.collect import SERVICES_OF_CELL, Collector
from services.deployment.launch import (
    Proc,
    router_argv,
    service_argv,
    spawn,
    stop_all,
    wait_all,
    write_config,
)
from services.deployment.topology import client_of, for_cell, router_of
from services.transport import Transport, ZenohConfig
from services.transport.ports import free_port
from teleop_config.cell import with_updates
from teleop_records.records import Records

__all__ = ["CellResult", "CellsRun", "cell_names", "run_cells"]


def cell_names(n: int) -> list[str]:
    return [f"cell{i}" for i in range(n)]


@dataclass
class CellResult:
    cell: str
    records: Records
    finals: dict[str, dict]
    complete: bool
    exit_codes: dict[str, int]
    #: Fraction of the run's ticks each service reported (realtime controllers may skip).
    coverage: dict[str, float] = field(default_factory=dict)
    #: Per-tick ``[period_ns, compute_ns]`` of each service, as the collector received them.
    loop_ns: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.complete and all(code == 0 for code in self.exit_codes.values())

    def rejected_total(self) -> int:
        """Messages any service of this cell rejected (for instance another cell's)."""
        return sum(sum(f.get("rejected", {}).values()) for f in self.finals.values())


@dataclass
class CellsRun:
    cells: dict[str, CellResult]
    wall_s: float
    finished: bool
    router_exit: int | None
    logs: dict[str, list[str]] = field(default_factory=dict)
    #: The recorder's exit code (``recorder=True``), else None.
    recorder_exit: int | None = None

    @property
    def ok(self) -> bool:
        return (self.finished and all(c.ok for c in self.cells.values())
                and self.recorder_exit in (None, 0))


def _start_router(config, workdir: Path, echo) -> tuple[Proc, str]:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    path = write_config(workdir / "router.json", router_of(config, [endpoint]))
    proc = spawn("router", router_argv(path), echo=echo)
    if not proc.wait_line("listening on", 20.0):
        raise RuntimeError("router did not start:\n" + "\n".join(proc.tail()))
    return proc, endpoint


def run_cells(
    config,
    n_cells: int,
    *,
    timeout_s: float = 600.0,
    echo: Callable[[str], None] | None = None,
    services: tuple[str, ...] = SERVICES_OF_CELL,
    monitor: Callable[[dict[str, Proc], dict[str, Collector]], None] | None = None,
    recorder: bool = False,
) -> CellsRun:
    """Run ``n_cells`` copies of ``config``'s cell through one router; see the module doc.

    ``monitor(procs, collectors)`` (benchmarks) runs in a thread once every process is
    started; ``procs`` has the router under ``"router"`` and ``"<cell>/<service>"``.
    ``recorder``: one recorder process, started first, with ``config``'s recorder section
    and ``recorder.cells`` = every cell; when that section records (``rrd_path``), the loops
    of every cell wait for the recorder's presence in their cell before tick 0.
    """
    configs = {name: for_cell(config, name) for name in cell_names(n_cells)}
    procs: dict[str, Proc] = {}
    collectors = {name: Collector(cfg) for name, cfg in configs.items()}
    t0 = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="teleop-cells-") as tmp:
        workdir = Path(tmp)
        router, endpoint = _start_router(config, workdir, echo)
        try:
            probe = ZenohConfig(mode="client", connect=[endpoint],
                                prefix=config.transport.prefix)
            with Transport(probe) as transport:
                for name, cfg in configs.items():
                    collectors[name].attach(transport, cfg)
                if recorder:
                    procs["recorder"] = _spawn_recorder(config, list(configs), endpoint,
                                                        workdir, echo)
                for name, cfg in configs.items():
                    path = write_config(workdir / f"{name}.json", client_of(cfg, endpoint))
                    for service in services:
                        key = f"{name}/{service}"
                        procs[key] = spawn(key, service_argv(service, path), echo=echo)
                if monitor is not None:
                    threading.Thread(target=monitor, args=({"router": router, **procs},
                                                           collectors), daemon=True).start()
                finished = wait_all(list(procs.values()), timeout_s)
                codes = stop_all(list(procs.values()))
                for collector in collectors.values():
                    collector.drain(services, timeout=2.0)
        finally:
            stop_all(list(procs.values()))
            router_exit = router.stop()
    cells = {
        name: CellResult(name, col.records(), col.finals, col.complete(),
                         {s: codes[f"{name}/{s}"] for s in services}, col.coverage(),
                         col.loop_ns())
        for name, col in collectors.items()
    }
    logs = {p.name: p.lines for p in [router, *procs.values()]}
    return CellsRun(cells, time.monotonic() - t0, finished, router_exit, logs,
                    codes.get("recorder"))


def _spawn_recorder(config, cells: list[str], endpoint: str, workdir: Path, echo) -> Proc:
    """The recorder of every cell: ``recorder.cells`` = ``cells``, a client of the router."""
    recording = with_updates(config.recorder, cells=cells)
    cfg = client_of(config.model_copy(update={"recorder": recording}), endpoint)
    return spawn("recorder", service_argv("recorder", write_config(workdir / "recorder.json",
                                                                    cfg)), echo=echo)
