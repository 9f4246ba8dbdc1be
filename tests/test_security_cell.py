"""The real cell (master-hw, master, slave, slave-hw, recorder: ``python -m services.run``) runs
through a router with mTLS and the default access policy, each service a TLS client with its
own certificate.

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
from pathlib import Path

import pytest
from security_peer import REPO_ROOT, SecurityPeer
from transport_fixtures import EVENT_TIMEOUT_S, free_tcp_port, unique_prefix

from services.procs import EXTRA_SERVICES, SERVICES
from services.security import default_policy, init_certs, tls_endpoint, tls_identity_overrides

pytestmark = pytest.mark.timeout(240)

TICKS = 200
#: Generous bound for the whole run (start-up of five processes on a loaded 2-core machine).
RUN_BOUND_S = 6 * EVENT_TIMEOUT_S


def _service_config(tmp: Path, name: str, endpoint: str, prefix: str, certs: Path) -> Path:
    config = {
        "cell": "cell0",
        "run": {"clock": "sim", "max_ticks": TICKS, "lockstep_timeout_s": 3600},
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


def test_cell_runs_through_a_tls_router_with_the_default_policy(tmp_path: Path) -> None:
    certs = tmp_path / "certs"
    init_certs(certs)
    policy_file = tmp_path / "policy.json"
    policy_file.write_text(default_policy().model_dump_json())
    prefix, endpoint = unique_prefix(), tls_endpoint("127.0.0.1", free_tcp_port())
    router = SecurityPeer(
        "router", "--listen", endpoint, "--certs", str(certs), "--prefix", prefix,
        "--policy", str(policy_file),
    )  # fmt: skip
    procs: dict[str, subprocess.Popen] = {}
    try:
        router.expect("READY", timeout=EVENT_TIMEOUT_S)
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
        logs = {n: (tmp_path / f"{n}.log").read_text()[-1500:] for n, c in codes.items() if c}
        assert all(code == 0 for code in codes.values()), (codes, logs)
        assert (tmp_path / "run.rrd").stat().st_size > 0
    finally:
        for proc in procs.values():
            if proc.poll() is None:
                proc.kill()
                proc.wait(timeout=EVENT_TIMEOUT_S)
        router.close()
