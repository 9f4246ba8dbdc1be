"""What a service process asks of the OS before a ``--clock realtime`` loop.

Three requests, each configured in ``run`` and each refused cleanly (a warning, the loop
runs anyway) where the OS does not allow it (plus, always: ``gc.freeze()`` after start-up,
Zenoh's threads at nice −10, and the recorder stepping aside to nice 10):

- ``realtime_priority``: SCHED_FIFO for the loop thread, as ros2_control or a PREEMPT_RT
  deployment would do. All four loops get it (a FIFO hardware loop beside a normal
  controller starves the controller; docs/performance.md).
- ``cpu_dma_latency_us``: hold ``/dev/cpu_dma_latency`` at this value for the life of the
  process (what ``cyclictest`` does). At 0 the idle CPUs poll instead of halting, so a
  loop does not wake from its sleep on a cold vCPU (docs/performance.md, "Realtime
  settings"). The price is power: idle CPUs spin while the request is held.
- ``cpu_affinity``: ``"by_site"`` (default) puts the master site's two processes on the
  first CPU and the slave site's on the second (where there are two); or per service, the
  CPUs its threads may run on (``{"slave": [1], ...}``). A site's hardware and controller
  take turns within a tick, so on one core they share one cache and never wait for each
  other's core (docs/performance.md, "Realtime settings").
"""

from __future__ import annotations

import gc
import logging
import os
import struct

from teleop_config.names import SIDE_OF

__all__ = ["RealtimeHold", "enter_realtime", "loop_priority", "rt_budget", "set_affinity",
           "site_cpus", "step_aside", "try_realtime_priority"]

log = logging.getLogger(__name__)

DMA_LATENCY_PATH = "/dev/cpu_dma_latency"
#: Where the kernel's realtime budget is read: the root cpu cgroup's (v1; it governs where
#: the kernel schedules realtime groups), else the system-wide setting.
RT_BUDGET_FILES = (("/sys/fs/cgroup/cpu/cpu.rt_runtime_us", "/sys/fs/cgroup/cpu/cpu.rt_period_us"),
                   ("/proc/sys/kernel/sched_rt_runtime_us", "/proc/sys/kernel/sched_rt_period_us"))


def rt_budget(files=RT_BUDGET_FILES) -> float | None:
    """The share of each CPU the kernel lets FIFO tasks use per period (runtime over period;
    0.95 by default, 1.0 when unlimited, None where unreadable). Beyond it every FIFO task
    of the CPU stops for the rest of the period (docs/performance.md, "RT throttling")."""
    for runtime_path, period_path in files:
        try:
            with open(runtime_path) as f:
                runtime = int(f.read())
            with open(period_path) as f:
                period = int(f.read())
        except (OSError, ValueError):
            continue
        return 1.0 if runtime < 0 else round(runtime / period, 3)
    return None


def try_realtime_priority(priority: int | None) -> bool:
    """Ask for SCHED_FIFO at ``priority`` for this thread; fall back cleanly (and say so)
    where refused."""
    if priority is None:
        return False
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (AttributeError, OSError) as exc:
        log.warning("realtime priority %s refused (%s); running with normal scheduling",
                    priority, exc)
        return False
    return True


def _threads() -> list[tuple[int, str]]:
    out = []
    for tid in os.listdir("/proc/self/task"):
        try:
            with open(f"/proc/self/task/{tid}/comm") as f:
                out.append((int(tid), f.read().strip()))
        except OSError:
            pass
    return out


class RealtimeHold:
    """The OS requests a realtime service holds; ``close()`` gives them back."""

    def __init__(self) -> None:
        self.priority = False
        self.dma_fd: int | None = None
        self.affinity: set[int] | None = None

    def close(self) -> None:
        if self.dma_fd is not None:
            os.close(self.dma_fd)  # the kernel drops the latency request with the fd
            self.dma_fd = None

    def describe(self) -> dict:
        return {"sched_fifo": self.priority, "cpu_dma_latency_held": self.dma_fd is not None,
                "cpu_affinity": None if self.affinity is None else sorted(self.affinity)}


def hold_cpu_dma_latency(latency_us: int | None, path: str = DMA_LATENCY_PATH) -> int | None:
    """Open ``path`` and write the request (a 32-bit int, µs); the fd, or None if refused."""
    if latency_us is None:
        return None
    fd = None
    try:
        fd = os.open(path, os.O_WRONLY)
        os.write(fd, struct.pack("i", latency_us))
    except OSError as exc:
        if fd is not None:
            os.close(fd)
        log.warning("cpu_dma_latency %s µs refused (%s); idle CPUs may halt", latency_us, exc)
        return None
    return fd


def set_affinity(cpus: list[int] | None) -> set[int] | None:
    if not cpus:
        return None
    wanted = set(cpus) & os.sched_getaffinity(0)
    if not wanted:
        log.warning("cpu_affinity %s: none of these CPUs is available; not pinned", cpus)
        return None
    # Every thread of the process (Zenoh's workers too): a thread is a task on Linux.
    for tid, _ in _threads():
        try:
            os.sched_setaffinity(tid, wanted)
        except OSError:  # a thread that just ended
            pass
    return wanted


#: Nice value of Zenoh's runtime threads in a realtime service whose loop is not FIFO.
ZENOH_THREAD_NICE = -10
#: With a FIFO loop, Zenoh's threads run FIFO this many levels from it, by site link
#: (``transport.site_link``). On ``"unix"`` Zenoh carries only what crosses sites (poses,
#: the site clock, telemetry): one level above the loop, the poses never wait for a busy
#: loop. On ``"zenoh"`` every joint state and torque passes the threads too: ten levels
#: below, so that they do not preempt the loop mid-tick (docs/performance.md, "Realtime
#: settings").
ZENOH_LEVELS_FROM_LOOP = {"unix": 1, "zenoh": -10}


def zenoh_thread_priority(loop_prio: int | None, site_link: str = "unix") -> int | None:
    """FIFO priority of a realtime service's Zenoh threads (see
    :data:`ZENOH_LEVELS_FROM_LOOP`), None without a FIFO loop."""
    if loop_prio is None:
        return None
    return min(99, max(1, loop_prio + ZENOH_LEVELS_FROM_LOOP[site_link]))


def _favour_zenoh_threads(fifo_priority: int | None) -> None:
    """Zenoh's threads carry the samples in and out. Beside a FIFO loop they run FIFO
    (:func:`zenoh_thread_priority`), so that nothing outside the realtime set delays a
    control sample: the kernel's autogroups give every other session as much CPU as this
    one whatever its nice value, so a niced CPU-bound process elsewhere can delay the
    cell's poses (docs/performance.md, "Realtime settings"). Without a FIFO loop: nice
    −10."""
    for tid, comm in _threads():
        if comm.startswith(("app-", "rx-", "tx-", "acc-", "net-")):
            try:
                if fifo_priority is not None:
                    os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(fifo_priority))
                else:
                    os.setpriority(os.PRIO_PROCESS, tid, ZENOH_THREAD_NICE)
            except OSError:  # not permitted, or a thread that just ended
                pass


def site_cpus(run_config, service: str) -> list[int] | None:
    """The CPUs of ``service`` under ``run_config.cpu_affinity`` (None: not pinned)."""
    affinity = run_config.cpu_affinity
    if affinity is None:
        return None
    if affinity == "by_site":
        if service not in SIDE_OF or SIDE_OF[service] not in ("master", "slave"):
            return None
        cpus = sorted(os.sched_getaffinity(0))
        if len(cpus) < 2:
            return None
        return [cpus[0] if SIDE_OF[service] == "master" else cpus[1]]
    return affinity.get(service)


def loop_priority(run_config, service: str) -> int | None:
    """SCHED_FIFO priority of ``service``'s loop: ``realtime_priority`` for the hardware,
    one below for the controllers (the hardware's deadline is the arm's clock; on a pinned
    site the hardware's tick preempts its controller, never the other way round)."""
    prio = run_config.realtime_priority
    if prio is None or service not in ("master", "slave"):
        return prio
    return max(prio - 1, 1)


def enter_realtime(run_config, service: str, site_link: str = "unix") -> RealtimeHold:
    """Apply ``run_config``'s realtime requests for ``service`` to this process
    (``site_link``: the cell's ``transport.site_link``, which places Zenoh's threads).

    Also freezes the garbage collector's view of everything allocated so far
    (``gc.freeze()``): the loop's collections then never walk the start-up heap.
    """
    hold = RealtimeHold()
    hold.affinity = set_affinity(site_cpus(run_config, service))
    hold.dma_fd = hold_cpu_dma_latency(run_config.cpu_dma_latency_us)
    prio = loop_priority(run_config, service)
    hold.priority = try_realtime_priority(prio)
    _favour_zenoh_threads(zenoh_thread_priority(prio, site_link) if hold.priority else None)
    gc.collect()
    gc.freeze()
    log.info("%s: realtime %s", service, hold.describe())
    return hold


#: Nice value of the recorder beside realtime loops (its threads, Rerun's included,
#: inherit it): it yields the CPU to the loop services' Zenoh threads (nice −10). It has a
#: backlog to catch up with; the loops do not. SCHED_IDLE was measured too and did no
#: better for the loops (docs/recording.md), and a starved recorder may not finish its
#: recording in time, so nice 10 it is.
RECORDER_NICE = 10


def step_aside(run_config, service: str = "recorder") -> None:
    """For a process beside realtime loops (the recorder): nice 10, and its CPUs if
    ``run.cpu_affinity`` names them. Call it before the process starts its threads."""
    set_affinity(site_cpus(run_config, service))
    try:
        os.setpriority(os.PRIO_PROCESS, 0, RECORDER_NICE)
    except OSError as exc:  # raising one's own nice value is always allowed; be safe anyway
        log.warning("%s: could not lower its priority (%s)", service, exc)
