"""Stopping is idempotent and bounded (services/stopping.py): two or three SIGTERMs in quick
succession end every service and the router within 2 s — real processes, in start-up, in a
running lockstep cell, and a bare loop that hammers the stop event while the signals land."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import threading
import time

import pytest

from services.deployment.launch import spawn, write_config
from services.orchestrator import run_cell
from services.stopping import STOP_GRACE_S
from services.transport import Transport
from services.transport.ports import free_port
from teleop_config.cell import load_config, with_updates
from teleop_config.names import EXTRA_SERVICES, SERVICES
from tests.support.configs import unique_prefix

pytestmark = pytest.mark.timeout(180)

#: What the brief asks: from the first signal to the process's exit.
BOUND_S = 2.0
#: Exit codes of a stop: clean (0), ended by the grace (128 + SIGTERM), or a signal that
#: came during the interpreter's last moments, after it restored the default handler.
STOPPED = (0, 128 + signal.SIGTERM, -signal.SIGTERM)


def _burst(pid: int, n: int) -> None:
    for _ in range(n):
        os.kill(pid, signal.SIGTERM)
        time.sleep(0.0005)


def _exit_time(popen: subprocess.Popen, since: float) -> float:
    try:
        popen.wait(timeout=10)
    except subprocess.TimeoutExpired:
        popen.kill()
        popen.wait()
        return float("inf")
    return time.monotonic() - since


HAMMER = textwrap.dedent("""
    import sys, threading
    from services.stopping import install
    stop = threading.Event()
    install(stop, name="hammer")
    print("READY", flush=True)
    stop.wait()                # what the router does
    for _ in range(20000):     # in and out of the event's lock while the next signals land
        stop.wait(0)
    sys.exit(0)
""")


@pytest.mark.parametrize("signals", [2, 3])
def test_signals_landing_on_a_thread_that_waits_on_the_stop_event_never_deadlock(signals):
    """The old handler (``signal.signal(SIGTERM, lambda *_: stop.set())``) deadlocked here
    in 6-7 of 16 processes: the second signal hit the main thread inside ``Event.wait``,
    holding the event's lock, which ``set`` then waited for. Now every stop is clean (exit
    0, not the grace's) and quick."""
    for _ in range(12):
        proc = subprocess.Popen([sys.executable, "-c", HAMMER], stdout=subprocess.PIPE,
                                text=True)
        assert proc.stdout.readline().strip() == "READY"
        t0 = time.monotonic()
        _burst(proc.pid, signals)
        took = _exit_time(proc, t0)
        assert proc.returncode == 0 and took < 1.0, (proc.returncode, took)


def _router(tmp_path, name: str):
    cfg = load_config(overrides={"transport.prefix": unique_prefix()}, environ={})
    path = write_config(tmp_path / f"{name}.json", cfg)
    return spawn(name, [sys.executable, "-m", "services.router", "--config", str(path),
                        "--name", name, "--listen", f"tcp/127.0.0.1:{free_port()}"])


@pytest.mark.parametrize("signals", [2, 3])
@pytest.mark.slow
def test_the_router_stops_once_and_within_the_bound_on_repeated_sigterms(tmp_path, signals):
    routers = [_router(tmp_path, f"r{i}") for i in range(4)]
    try:
        for r in routers:
            assert r.wait_line("listening", 60), r.tail()
        for r in routers:
            t0 = time.monotonic()
            _burst(r.pid, signals)
            took = _exit_time(r.popen, t0)
            assert took < BOUND_S, (took, r.tail())
            assert r.popen.returncode == 0, r.tail()  # a clean stop, not the grace's
            assert r.wait_line("stopped", 2), r.tail()  # (output drains after the exit)
            assert sum(f"router {r.name} stopping" in line for line in r.lines) == 1
    finally:
        for r in routers:
            r.stop(1)


def _cell(prefix: str, **overrides):
    return load_config(overrides={"transport.prefix": prefix, **overrides}, environ={})


@pytest.mark.parametrize("signals", [2, 3])
@pytest.mark.slow
def test_every_service_waiting_for_its_peers_stops_within_the_bound(tmp_path, signals):
    """Alone, each service waits ``startup_timeout_s`` (30 s) for the others; a stop ends
    that wait within the grace (the recorder, which does not wait, stops cleanly)."""
    prefix = unique_prefix()
    hub_port = free_port()
    cfg = _cell(prefix)
    hub_cfg = with_updates(cfg.transport, mode="peer", listen=[f"tcp/127.0.0.1:{hub_port}"])
    svc_cfg = with_updates(cfg, transport=with_updates(
        cfg.transport, connect=[f"tcp/127.0.0.1:{hub_port}"], listen=["tcp/127.0.0.1:0"]))
    path = write_config(tmp_path / "cell.json", svc_cfg)
    # the recorder first: it ends by itself once it has seen the four services leave
    names = [*EXTRA_SERVICES, *SERVICES]
    with Transport(hub_cfg) as hub:
        presence = hub.watch_presence()
        procs = {n: spawn(n, [sys.executable, "-m", "services.run", n, "--config", str(path)])
                 for n in names}
        try:
            from teleop_config.names import SIDE_OF

            assert presence.wait_for([f"{SIDE_OF[n]}/{n}" for n in names], 90), {
                n: p.tail() for n, p in procs.items()}
            for p in procs.values():  # the handlers come right after the presence token
                assert p.wait_line("stop signals handled", 30), p.tail()
            took = {}
            for n, p in procs.items():
                t0 = time.monotonic()
                _burst(p.pid, signals)
                took[n] = _exit_time(p.popen, t0)
            codes = {n: p.popen.returncode for n, p in procs.items()}
            assert all(t < BOUND_S for t in took.values()), (took, codes)
            assert all(c in STOPPED for c in codes.values()), codes
            for n, p in procs.items():
                assert p.wait_line("SIGTERM: stopping", 2), p.tail()  # (output drains late)
                assert codes[n] != -signal.SIGTERM, p.tail()
        finally:
            for p in procs.values():
                p.stop(1)


@pytest.mark.parametrize("signals", [2, 3])
@pytest.mark.slow
def test_a_running_cell_stops_within_the_bound_on_repeated_sigterms(signals):
    """Mid-run (lockstep), every process gets ``signals`` SIGTERMs at once."""
    cfg = _cell(unique_prefix(), **{"run.max_ticks": 60_000,
                                    "recorder.sinks.rrd_path": None})
    took: dict[str, float] = {}

    def control(procs, run):
        assert run.wait_progress("slave", 300, 120)
        t0 = time.monotonic()
        for p in list(procs.values()):
            threading.Thread(target=_burst, args=(p.pid, signals), daemon=True).start()
        for name, p in list(procs.items()):
            took[name] = _exit_time(p, t0)

    run = run_cell(cfg, control=control, services=(*SERVICES, "recorder"), timeout_s=150)
    assert set(took) == {*SERVICES, "recorder"}
    assert all(t < BOUND_S for t in took.values()), (took, run.exit_codes)
    assert all(c in STOPPED for c in run.exit_codes.values()), run.exit_codes
    for name, lines in run.logs.items():
        assert any("SIGTERM: stopping" in line for line in lines), (name, lines[-10:])


def test_the_grace_is_below_the_bound():
    assert STOP_GRACE_S < BOUND_S - 0.3
