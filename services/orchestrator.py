"""``teleop up`` / ``teleop demo``: the four services as separate OS processes on loopback.

The orchestrator opens its own Zenoh session as the hub the services connect to (peer mode,
no router, multicast scouting off; gossip then links the services to each other directly),
writes each service's effective configuration to a JSON file, starts
``python -m services.run NAME --config FILE`` for each, streams their logs with a prefix,
collects their telemetry into :class:`~teleop_records.records.Records`, and stops them all on
Ctrl-C or as soon as one of them fails.
"""

from __future__ import annotations

import json
import subprocess
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from services.deployment import launch
from services.nodes import build
from services.procs.recorder_cells import other_cells_problem
from services.telemetry import RELAY_STREAM, RecordAssembler, decode_batch
from services.transport import Transport, ZenohConfig
from services.transport.ports import free_port
from teleop_config.cell import ConfigError
from teleop_config.names import SERVICES
from teleop_records.records import Records

__all__ = ["CellRun", "run_cell"]


@dataclass
class CellRun:
    records: Records
    finals: dict[str, dict]
    exit_codes: dict[str, int]
    complete: bool
    wall_s: float
    logs: dict[str, list[str]] = field(default_factory=dict)
    telemetry_rejected: int = 0
    #: Newest tick received from each service's telemetry (updated while running).
    progress: dict[str, int] = field(default_factory=dict)
    #: Rows received from each service's telemetry (ticks it reported).
    rows: dict[str, int] = field(default_factory=dict)
    #: Each service's newest ``live`` counters (rejections, resyncs; updated while running).
    live: dict[str, dict] = field(default_factory=dict)
    #: Start (or restart) a service of this run: ``spawn("master")`` (for tests, faults).
    spawn: Callable[[str], subprocess.Popen] | None = None
    #: Notified at every telemetry batch (while running); guards ``progress``.
    arrived: threading.Condition = field(default_factory=threading.Condition)
    #: The endpoint the services join (a peer of this process), e.g. ``tcp/127.0.0.1:PORT``.
    hub: str = ""

    def wait_progress(self, service: str, tick: int, timeout: float) -> bool:
        """Block until ``service``'s telemetry reached ``tick`` (woken at every batch);
        False after ``timeout`` s."""
        with self.arrived:
            return self.arrived.wait_for(lambda: self.progress.get(service, -1) >= tick,
                                         timeout)

    def wait_live(self, service: str, counter: str, at_least: float, timeout: float) -> bool:
        """Block until ``service``'s live ``counter`` (e.g. ``"rejected"``) reached
        ``at_least`` (woken at every batch); False after ``timeout`` s."""
        with self.arrived:
            return self.arrived.wait_for(
                lambda: self.live.get(service, {}).get(counter, 0) >= at_least, timeout)

    @property
    def ok(self) -> bool:
        """Every service exited 0 and the records are complete (lockstep: every tick of every
        service; realtime: every row a service produced arrived)."""
        return self.complete and all(code == 0 for code in self.exit_codes.values())


def _service_config(config, hub: str) -> dict:
    """The services' config: peers of the hub; a recorder takes the orchestrator's relay
    of the telemetry (``recorder.telemetry``), so each loop sends every batch once."""
    transport = config.transport.model_copy(update={
        "mode": "peer", "connect": [hub], "listen": ["tcp/127.0.0.1:0"],
    })
    recorder = config.recorder.model_copy(update={"telemetry": "relay"})
    return config.model_copy(update={"transport": transport, "recorder": recorder}
                             ).model_dump(mode="json")


def _spawn(name: str, path: Path, logs, echo) -> subprocess.Popen:
    """``python -m services.run NAME --config PATH`` through
    :func:`services.deployment.launch.spawn` (output piped into ``logs[name]``, echoed with the
    name, ``PYTHONUNBUFFERED``)."""
    proc = launch.spawn(name, launch.service_argv(name, path), echo=echo)
    logs[name] = proc.lines
    return proc.popen


def run_cell(
    config,
    *,
    echo: Callable[[str], None] | None = None,
    on_progress: Callable[[int, int], None] | None = None,
    services: tuple[str, ...] = SERVICES,
    control: Callable[[dict[str, subprocess.Popen], CellRun], None] | None = None,
    timeout_s: float = 600.0,
    on_start: Callable[[str], None] | None = None,
) -> CellRun:
    """Run the cell's four services to the end of the motion and collect their records.

    ``control(procs, run)`` (tests, fault injection) runs in a thread beside the processes;
    ``on_start(hub)`` is told the endpoint the services join (``teleop status`` attaches
    there, as does ``CellRun.hub``).
    """
    problem = other_cells_problem(config)
    if problem is not None:
        raise ConfigError(f"invalid configuration:\n  {problem}")
    build.compile_kernels(config)  # once here, not in each service at start-up
    port = free_port()
    hub = f"tcp/127.0.0.1:{port}"
    hub_cfg = config.transport.model_copy(update={"mode": "peer", "listen": [hub], "connect": []})
    motion = build.motion_of(config)
    n = config.run.max_ticks or motion.ticks(1.0 / config.run.rate_hz)
    assembler = RecordAssembler(n, 6, 7)
    lock = threading.Condition()  # notified at every batch (CellRun.wait_progress)
    rejected = [0]
    progress: dict[str, int] = {}
    live: dict[str, dict] = {}

    relay: list = []  # the recorder's copy of the telemetry (when one runs)

    def on_batch(payload: bytes) -> None:
        try:
            batch = decode_batch(payload)
        except ValueError:
            rejected[0] += 1
            return
        if relay:
            relay[0].put(payload)
        with lock:
            assembler.add(batch)
            progress[batch.service] = max(progress.get(batch.service, -1),
                                          batch.start_tick + batch.n - 1)
            if batch.live is not None:
                live[batch.service] = batch.live
            lock.notify_all()
        if on_progress is not None and batch.service == "slave":
            on_progress(min(batch.start_tick + batch.n, n), n)

    logs: dict[str, list[str]] = {}
    procs: dict[str, subprocess.Popen] = {}
    t0 = time.monotonic()
    with Transport(ZenohConfig.model_validate(hub_cfg.model_dump())) as hub_transport, \
            tempfile.TemporaryDirectory(prefix="teleop-") as tmp:
        hub_transport.subscribe(hub_transport.keys.prefix + "/" + config.cell + "/*/telemetry/*",
                                on_batch)
        path = Path(tmp) / "cell.json"
        path.write_text(json.dumps(_service_config(config, hub)))
        try:
            if config.recorder.sinks.any and "recorder" not in services:
                services = ("recorder", *services)
            if "recorder" in services:
                relay.append(hub_transport.publisher(hub_transport.key("system", RELAY_STREAM)))
            for name in services:
                procs[name] = _spawn(name, path, logs, echo)
            run = CellRun(assembler.records, assembler.finals, {}, False, 0.0, logs,
                          progress=progress, live=live, arrived=lock, hub=hub)
            if on_start is not None:
                on_start(hub)

            def spawn(name: str) -> subprocess.Popen:
                procs[name] = _spawn(name, path, logs, echo)
                return procs[name]

            run.spawn = spawn
            if control is not None:
                threading.Thread(target=control, args=(procs, run), daemon=True).start()
            _wait_all(procs, t0 + timeout_s)
        except KeyboardInterrupt:
            _terminate(procs)
            raise
        finally:
            _terminate(procs)
        _drain_telemetry(assembler, lock)
    with lock:
        records = assembler.finish()
        rows = {name: int(f.sum()) for name, f in assembler.filled.items()}
        complete = assembler.complete()
    if config.run.clock == "realtime":
        complete = _rows_all_arrived(rows, assembler.finals)
    return CellRun(records, dict(assembler.finals), {k: p.returncode for k, p in procs.items()},
                   complete, time.monotonic() - t0, logs, rejected[0], progress, rows=rows,
                   live=live, hub=hub)


def _rows_all_arrived(rows: dict[str, int], finals: dict[str, dict]) -> bool:
    """Realtime completeness: a controller skips the ticks it could not answer in time, so
    "complete" means every row each service says it produced (``loop.ticks``) arrived (the
    scenario assertion ``records_complete`` also checks the hardware loops' ticks)."""
    produced = {n: (finals.get(n, {}).get("loop") or {}).get("ticks") for n in SERVICES}
    return all(produced[n] is not None and rows.get(n) == produced[n] for n in SERVICES)


def _wait_all(procs: dict[str, subprocess.Popen], deadline: float) -> None:
    """Until every process exited; the first failure (non-zero, not killed by a test)
    stops the others."""
    while True:
        codes = {k: p.poll() for k, p in list(procs.items())}
        if all(c is not None for c in codes.values()):
            return
        if any(c not in (None, 0) and c > 0 for c in codes.values()):
            _terminate(procs)
            return
        if time.monotonic() > deadline:
            _terminate(procs)
            return
        time.sleep(0.05)


def _terminate(procs: dict[str, subprocess.Popen]) -> None:
    for p in procs.values():
        if p.poll() is None:
            p.terminate()
    for p in procs.values():
        try:
            p.wait(timeout=5)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def _drain_telemetry(assembler: RecordAssembler, arrived: threading.Condition,
                     wait_s: float = 1.0) -> None:
    """The last batches travel after the processes exit: wait for them (woken at every
    batch), at most ``wait_s``."""
    with arrived:
        arrived.wait_for(lambda: assembler.complete()
                         and len(assembler.finals) == len(assembler.filled), wait_s)
