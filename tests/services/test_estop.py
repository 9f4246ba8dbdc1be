"""The emergency stop: the latch's rule, its messages, and ``teleop estop`` on real processes.

The library scenarios ``estop_contact``, ``estop_partition`` and ``estop_refused_clear``
(tests/services/test_scenario_library.py) press and clear it from the timeline in lockstep; here the
button itself: the CLI as a user runs it against a running realtime cell whose slave
controller is frozen, and forged or malformed messages on the button's key.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from services.orchestrator import run_cell
from services.procs.estop import EStopLatch
from services.transport import Transport, ZenohConfig
from services.wire import StreamPublisher
from teleop_config.cell import load_config
from teleop_wire import DecodeError, EStop, EStopState, decode, encode
from tests.support.configs import unique_prefix

# --------------------------------------------------------------------------- the rule


def _latch() -> EStopLatch:
    ids = iter(["a" * 16, "b" * 16])
    return EStopLatch(0.05, new_id=lambda: next(ids))


def test_a_press_latches_once_and_a_clear_must_name_the_latch():
    latch = _latch()
    assert latch.press(10) and not latch.press(11)  # pressing again changes nothing
    assert latch.latched and latch.latch == "a" * 16
    assert not latch.clear(20, "b" * 16, 0.0, True)  # another latch (a replayed clear)
    assert "names latch" in latch.refused and latch.latched
    assert not latch.clear(21, "", 0.0, True)
    assert latch.clear(22, "a" * 16, 0.0, True) and not latch.latched
    assert latch.intervals == [[10, 22]] and latch.refusals == 2
    assert latch.press(30) and latch.latch == "b" * 16  # a new press, a new latch
    assert latch.intervals == [[10, 22], [30, None]]


@pytest.mark.parametrize("speed, peer, why", [
    (0.2, True, "this arm is moving"),
    (0.0, False, "the other site's arm is moving"),
    (0.0, None, "not known to be at rest"),
])
def test_a_clear_is_refused_unless_both_arms_are_at_rest(speed, peer, why):
    latch = _latch()
    latch.press(0)
    assert not latch.clear(5, "a" * 16, speed, peer)
    assert why in latch.refused and latch.latched and latch.intervals == [[0, None]]


# --------------------------------------------------------------------------- the messages


def _head(seq=1):
    return {"sender_id": "cell0/estop", "seq": seq, "tick": 0, "stamp_ns": 1}


@pytest.mark.filterwarnings("ignore::UserWarning")  # pydantic warns serialising bad fields
def test_estop_messages_round_trip_and_bad_bodies_are_rejected():
    press = EStop(**_head(), press=True, reason="the operator")
    assert decode(encode(press), EStop) == press
    state = EStopState(**_head(), latched=True, latch="0" * 16, at_rest=True,
                       speed_rad_per_s=0.01)
    assert decode(encode(state), EStopState) == state
    for bad in (EStop.model_construct(**_head(), press=True, latch="NOT-HEX", reason=""),
                EStop.model_construct(**_head(), press="yes", latch="", reason=""),
                EStopState.model_construct(**_head(), latched=True, latch="", at_rest=True,
                                           speed_rad_per_s=float("inf"), refused="")):
        data = encode(bad) if np.isfinite(getattr(bad, "speed_rad_per_s", 0.0)) else None
        if data is None:  # json refuses to write inf: splice the literal into the body
            good = encode(state.model_copy(update={"speed_rad_per_s": 0.5}))
            data = _with_crc(good[:-4].replace(b"0.5", b"1e999"))
        with pytest.raises(DecodeError):
            decode(data)


def _with_crc(body: bytes) -> bytes:
    import struct
    import zlib

    body = body[:64] + struct.pack("<I", len(body) - 68) + body[68:]
    return body + struct.pack("<I", zlib.crc32(body))


# --------------------------------------------------------------------------- real processes


def _cli(run, config, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "services.cli", "estop", *args, "--connect", run.hub,
         "--prefix", config.transport.prefix, "--cell", config.cell, "--timeout-s", "10"],
        capture_output=True, text=True, timeout=90)


@pytest.mark.timeout(300)
@pytest.mark.slow
def test_teleop_estop_holds_a_realtime_cell_whose_slave_controller_is_frozen():
    """Pressed in contact while the slave controller is SIGSTOPped, the stop is latched by
    both hardware services themselves; it holds after the controller continues (its torque
    commands are ignored), and the clear re-engages the cell without a jump."""
    config = load_config(overrides={
        "transport.prefix": unique_prefix(), "run.clock": "realtime",
        "run.motion": "wall_contact", "run.max_ticks": 20000}, environ={})
    done: dict = {}

    def control(procs, run):
        if not run.wait_progress("slave-hw", 5000, 120):  # pushing on the wall, holding
            return
        procs["slave"].send_signal(signal.SIGSTOP)
        done["t0"] = time.monotonic()
        try:
            done["press"] = _cli(run, config)
            done["t_press"] = time.monotonic() - done["t0"]
        finally:  # half a second of the arm's clock frozen, then a second running
            run.wait_progress("slave-hw", run.progress.get("slave-hw", 0) + 500, 60)
            procs["slave"].send_signal(signal.SIGCONT)
        # the controller's commands flow again; the latch must hold
        run.wait_progress("slave-hw", run.progress.get("slave-hw", 0) + 1000, 60)
        done["clear"] = _cli(run, config, "--clear")

    run = run_cell(config, control=control, timeout_s=240)
    assert {"press", "clear"} <= set(done), (done, run.exit_codes, run.wall_s)
    press, clear = done["press"], done["clear"]
    assert press.returncode == 0, press.stdout + press.stderr
    assert "master-hw: latched" in press.stdout and "slave-hw: latched" in press.stdout
    assert clear.returncode == 0, clear.stdout + clear.stderr
    assert all(code == 0 for code in run.exit_codes.values()), run.exit_codes
    (a, b), = run.finals["slave-hw"]["estop"]["latched_ticks"]
    assert len(run.finals["master-hw"]["estop"]["latched_ticks"]) == 1
    assert b - a > 1500  # the press, half a second frozen, a second running, the clear
    qd = run.records.arrays["qd_s"][a + 20:b]
    assert np.abs(qd).max() < 0.01  # braked from the watchdog's 20 ticks to the clear
    states = [(t.tick, t.change) for t in run.records.transitions if t.side == "slave"]
    after = [change for tick, change in states if tick >= b]
    assert after[:2] == ["ESTOP->HOLD", "HOLD->ENGAGED"], (
        (a, b), run.records.transitions, run.logs, sorted(run.finals))
    t = next(tick for tick, change in states if tick >= b and change == "HOLD->ENGAGED")
    assert np.linalg.norm(run.records.arrays["e_s"][t, :3]) * 1000.0 <= 1.0  # no jump


@pytest.mark.timeout(300)
@pytest.mark.slow
def test_forged_and_malformed_button_messages_are_counted_and_latch_nothing():
    """Garbage, a message with a bad body, and a clear of a latch that does not exist, on
    ``operator/estop`` of a running lockstep cell: each is dropped (the first two counted
    by both hardware services), and nothing is latched."""
    prefix = unique_prefix()
    config = load_config(overrides={"transport.prefix": prefix, "run.max_ticks": 6000},
                         environ={})
    sent: list = []
    counted: dict[str, bool] = {}

    def control(procs, run):
        if not run.wait_progress("slave-hw", 500, 120):
            return
        with Transport(ZenohConfig(prefix=prefix, connect=[run.hub], listen=[])) as t:
            raw = t.publisher(t.key("operator", "estop"))
            pub = StreamPublisher(raw, f"{config.cell}/estop")
            if not raw.wait_matched(10):
                return
            bad = EStop.model_construct(**pub.header(0), press=True, latch="zz", reason="")
            for payload in (b"\x00garbage", encode(bad),
                            encode(EStop(**pub.header(0), press=False, latch="c" * 16))):
                raw.put(payload)
                sent.append((payload, run.progress.get("slave-hw", -1)))
            for hw in ("master-hw", "slave-hw"):  # both counted while the cell still runs
                counted[hw] = run.wait_live(hw, "rejected", 2, 60)

    run = run_cell(config, control=control)
    assert run.ok and len(sent) == 3, (sent, run.progress)
    assert counted == {"master-hw": True, "slave-hw": True}, (counted, sent, run.live)
    for hw in ("master-hw", "slave-hw"):
        assert run.finals[hw]["estop"] == {"latched_ticks": [], "refused_clears": 0}
        assert sum(run.finals[hw]["rejected"].values()) == 2, run.finals[hw]["rejected"]
    assert not any("ESTOP" in t.change for t in run.records.transitions)
