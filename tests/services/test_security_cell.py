"""The real cell (master-hw, master, slave, slave-hw, recorder: ``python -m services.run``) runs
through a router with mTLS and the default access policy, each service a TLS client with its
own certificate, while an intruder with another identity of the same CA publishes master
poses and slave torque commands under spoofed sender ids: none is applied (the recorded run
equals the reference bit for bit).

The run uses the lockstep clock with a very long ``lockstep_timeout_s``: if the policy denied
any key a service needs, a loop would wait for it (far beyond the bound on the processes'
exit) instead of finishing. Checked: with an earlier version of the policy, which lacked the
hardware's lockstep read of the other site's joint state, this test timed out.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from dashboards.readback import load_recording
from services.local import run_reference
from services.security import default_policy, init_certs, tls_endpoint, tls_identity_overrides
from services.transport import Transport, ZenohConfig
from teleop_config.cell import load_config
from teleop_config.names import EXTRA_SERVICES, SERVICES
from tests.support.configs import unique_prefix
from tests.support.security_peer import REPO_ROOT, SecurityPeer
from tests.support.transport_fixtures import EVENT_TIMEOUT_S, free_port

pytestmark = pytest.mark.timeout(240)

TICKS = 200
#: Generous bound for the whole run (start-up of five processes on a loaded 2-core machine).
RUN_BOUND_S = 6 * EVENT_TIMEOUT_S


def _service_config(tmp: Path, name: str, endpoint: str, prefix: str, certs: Path) -> Path:
    config = {
        "cell": "cell0",
        "run": {"clock": "sim", "max_ticks": TICKS, "lockstep_timeout_s": 600},
        "recorder": {"sinks": {"rrd_path": str(tmp / "run.rrd")}},
        "transport": {
            "mode": "client",
            "connect": [endpoint],
            "prefix": prefix,
            "json5_overrides": tls_identity_overrides(certs, name),
        },
    }
    path = tmp / f"{name}.json"
    path.write_text(json.dumps(config))
    return path


_SENT = [0]
_CONNECTED = threading.Event()  # the intruder has published 5 rounds


def _intrude(certs: Path, endpoint: str, prefix: str, stop: threading.Event) -> None:
    """Another identity of the same CA (the recorder's certificate) spoofs the master's
    sender id and publishes master poses and slave torque commands while the cell runs."""
    from services.nodes.samples import PoseSample
    from services.wire import StreamPublisher, pose_msg, torque_msg
    from teleop_core.control import PoseTwist
    from teleop_core.safety.states import SafetyState

    config = ZenohConfig(mode="client", connect=[endpoint], prefix=prefix,
                         json5_overrides=tls_identity_overrides(certs, "recorder"))
    with Transport(config) as transport:
        poses = StreamPublisher(transport.publisher(transport.key("master", "pose")),
                                "cell0/master")
        torques = StreamPublisher(transport.publisher(transport.key("slave", "hw/torque_cmd")),
                                  "cell0/slave")
        far = PoseTwist(np.array([0.9, 0.3, 0.2]), np.array([0.0, 0.0, 0.0, 1.0]),
                        np.zeros(3), np.zeros(3))
        tick = 0
        while not stop.wait(0.01):
            tick += 1
            poses.put(pose_msg(poses, PoseSample(tick, far, np.zeros(6),
                                                 SafetyState.ENGAGED), None))
            torques.put(torque_msg(torques, tick, np.full(7, 50.0)))
            _SENT[0] += 1
            if _SENT[0] >= 5:
                _CONNECTED.set()


@pytest.mark.slow
def test_cell_runs_through_a_tls_router_with_the_default_policy(tmp_path: Path) -> None:
    certs = tmp_path / "certs"
    init_certs(certs)
    policy_file = tmp_path / "policy.json"
    policy_file.write_text(default_policy().model_dump_json())
    prefix, endpoint = unique_prefix(), tls_endpoint("127.0.0.1", free_port())
    router = SecurityPeer(
        "router", "--listen", endpoint, "--certs", str(certs), "--prefix", prefix,
        "--policy", str(policy_file),
    )  # fmt: skip
    procs: dict[str, subprocess.Popen] = {}
    try:
        router.expect("READY", timeout=EVENT_TIMEOUT_S)
        stop = threading.Event()
        intruder = threading.Thread(
            target=_intrude, args=(certs, endpoint, prefix, stop), daemon=True
        )
        intruder.start()
        _CONNECTED.wait(EVENT_TIMEOUT_S)  # the intruder is connected
        env = dict(os.environ, PYTHONPATH=str(REPO_ROOT))
        for name in SERVICES + EXTRA_SERVICES:
            config = _service_config(tmp_path, name, endpoint, prefix, certs)
            procs[name] = subprocess.Popen(
                [sys.executable, "-m", "services.run", name, "--config", str(config)],
                stdout=subprocess.DEVNULL,
                stderr=(tmp_path / f"{name}.log").open("w"),
                env=env,
                cwd=tmp_path,
            )
        codes = {name: proc.wait(timeout=RUN_BOUND_S) for name, proc in procs.items()}
        stop.set()
        intruder.join(timeout=EVENT_TIMEOUT_S)
        logs = {n: (tmp_path / f"{n}.log").read_text()[-1500:] for n, c in codes.items() if c}
        assert all(code == 0 for code in codes.values()), (codes, logs)
        assert _SENT[0] > 10, "the intruder really published while the cell ran"
        # Nothing the intruder sent was applied: the recorded run equals the reference.
        recorded = load_recording(tmp_path / "run.rrd").records
        reference = run_reference(load_config(overrides={"run.max_ticks": TICKS})).records
        assert recorded.equal(reference) == []
    finally:
        for proc in procs.values():
            if proc.poll() is None:
                proc.kill()
                proc.wait(timeout=EVENT_TIMEOUT_S)
        router.close()
