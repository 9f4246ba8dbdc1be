"""A lockstep run that cannot go on ends, naming the stream (services/procs/runtime.py,
``LockstepStuck``): real processes over Zenoh, every torque command corrupted on the way to
the slave's hardware. A sender that sends nothing (frozen) is waited for instead: that is
the scenario library's ``slave_freeze_long``."""

from __future__ import annotations

import pytest

from services.orchestrator import run_cell
from services.run import EXIT_STUCK
from teleop_config.cell import load_config
from teleop_config.faults.models import Corrupt
from tests.support.configs import unique_prefix


@pytest.mark.slow
def test_a_stream_whose_every_message_is_rejected_ends_the_run_naming_it():
    cfg = load_config(overrides={
        "run.clock": "sim", "run.max_ticks": 400, "run.lockstep_timeout_s": 1.0,
        "transport.prefix": unique_prefix(),
        "impairments": [Corrupt(stream="slave/hw/torque_cmd", probability=1.0).model_dump(
            mode="json")],
    }, environ={})
    run = run_cell(cfg, timeout_s=120.0)
    assert run.exit_codes["slave-hw"] == EXIT_STUCK, run.exit_codes
    log = "\n".join(run.logs["slave-hw"])
    assert "slave/hw/torque_cmd" in log and "the run cannot go on" in log
    final = run.finals["slave-hw"]
    assert final["lockstep_timeouts"] == 1  # it ended at the first timeout, no crawl
    assert final["rejected"]["undecodable"] > 0
    # Nothing corrupted reached the arm: the slave's hardware ran only on its brake.
    assert final["loop"]["ticks"] <= 1
