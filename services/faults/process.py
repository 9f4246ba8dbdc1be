"""Process faults: kill (SIGKILL), freeze (SIGSTOP, SIGCONT after a while), restart.

A fault *starts* inside the faulted service, at an exact tick: its channel on the input
that paces it (a controller's ``<side>/hw/joint_state``, a hardware service's
``<side>/hw/torque_cmd``) sees the message of tick ``at`` arrive, waits ``GRACE_S`` for the
loop to finish the previous tick, and signals its own process. So a controller killed "at
tick T" has computed and published ticks < T; a hardware service has published the joint
state of tick T and applied the commands of ticks < T. Only a process that was already
running before ``at`` fires (a restarted one joins later and does not kill itself again).

What needs someone outside — SIGCONT at the end of a freeze, starting a new process for a
restart — is done by :func:`fault_control`, the ``control(procs, run)`` hook of
:func:`services.orchestrator.run_cell`. It waits on process state (polled every 10 ms) and
on ``run.wait_progress`` (woken at every telemetry batch, which carries 100 ticks in
lockstep): a restart lands 0-~150 ticks after the tick asked for, a SIGCONT
``duration_s`` of wall time after the stop.
"""

from __future__ import annotations

import os
import signal
import threading
import time
from pathlib import Path

from teleop_config.faults.process import ProcessFault

__all__ = ["GRACE_S", "fault_control", "trigger_for"]

#: The input stream whose arrival of tick T starts a fault of each service.
TRIGGER_STREAM = {
    "master": "master/hw/joint_state",
    "slave": "slave/hw/joint_state",
    "master-hw": "master/hw/torque_cmd",
    "slave-hw": "slave/hw/torque_cmd",
}
#: Whose progress counts ticks while a service is down: the other site's hardware.
CLOCK_OF = {"master": "slave-hw", "master-hw": "slave-hw", "slave": "master-hw",
            "slave-hw": "master-hw"}
GRACE_S = 0.03
POLL_S = 0.01


class _SelfSignal:
    """Runs in the faulted service: signals its own process when tick ``at`` arrives."""

    def __init__(self, faults: list[tuple[int, int]]) -> None:
        self._pending = sorted(faults)  # (tick, signal)
        self._first: int | None = None
        self._lock = threading.Lock()

    def check(self, tick: int) -> None:
        if tick < 0:
            return
        with self._lock:
            if self._first is None:
                self._first = tick
            due = [f for f in self._pending if f[0] <= tick and self._first < f[0]]
            self._pending = [f for f in self._pending if f not in due]
        for _, sig in due:
            time.sleep(GRACE_S)  # the loop finishes the previous tick (it waits for this one)
            os.kill(os.getpid(), sig)


def trigger_for(entries, stream: str, receiver: str, rate_hz: float) -> _SelfSignal | None:
    """The self-signal of ``receiver``'s process faults, on its pacing ``stream`` only."""
    if TRIGGER_STREAM.get(receiver) != stream:
        return None
    faults = [(f.at(rate_hz), signal.SIGSTOP if f.kind == "freeze" else signal.SIGKILL)
              for f in entries if isinstance(f, ProcessFault) and f.service == receiver]
    return _SelfSignal(faults) if faults else None


def _stopped(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] in ("T", "t")


def _until(predicate, deadline: float) -> bool:
    while not predicate():
        if time.monotonic() > deadline:
            return False
        time.sleep(POLL_S)
    return True


def fault_control(faults, rate_hz: float, log: list[dict] | None = None,
                  timeout_s: float = 600.0):
    """The ``control(procs, run)`` hook that completes ``faults`` (see the module
    docstring); what it did is appended to ``log`` (dicts with the progress seen)."""
    log = [] if log is None else log

    def one(fault, procs, run) -> None:
        deadline = time.monotonic() + timeout_s
        proc = procs[fault.service]
        entry = {"fault": fault.label, "service": fault.service, "at_tick": fault.at(rate_hz)}
        if fault.kind == "freeze":
            if _until(lambda: _stopped(proc.pid) or proc.poll() is not None, deadline):
                entry["stopped_progress"] = dict(run.progress)
                time.sleep(fault.duration_s)  # the fault's duration, not a synchronisation
                proc.send_signal(signal.SIGCONT)
                entry["continued_progress"] = dict(run.progress)
        elif _until(lambda: proc.poll() is not None, deadline):
            entry["exit_code"] = proc.returncode
            entry["died_progress"] = dict(run.progress)
            if fault.kind == "restart":
                clock, due = CLOCK_OF[fault.service], fault.at(rate_hz) + fault.down_ticks
                if run.wait_progress(clock, due, max(deadline - time.monotonic(), 0.0)):
                    run.spawn(fault.service)
                    entry["restarted_progress"] = dict(run.progress)
        log.append(entry)

    def control(procs, run) -> None:
        threads = [threading.Thread(target=one, args=(f, procs, run), daemon=True)
                   for f in faults]
        for t in threads:
            t.start()
        for t in threads:
            t.join()

    return control
