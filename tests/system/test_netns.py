"""Two sites and a router on three "hosts" of one machine (Linux network namespaces).

Layout (tests.support.twosites): the operator host runs master-hw and master, the remote
host slave and slave-hw, each site's services being clients of their site's router; the
router host runs the central router, the only path between the sites (no host forwards IP),
and the telemetry collectors. Addresses are 10.213.x.y inside the namespaces only.

* lockstep over the three hosts reproduces the loopback reference bit for bit;
* stopping the central router sends the slave to HOLD and the master to FADE (seen in their
  telemetry, which keeps arriving from each site), and both re-engage, without a jump, when
  it comes back — the same processes throughout.

Skipped, with the reason, when namespaces cannot be made here (not root, no iproute2); under
CI (``CI`` set) that fails instead (tests/conftest.py, ``requires_system``).
"""

from __future__ import annotations

import signal
import subprocess

import pytest

from services.deployment.launch import wait_all
from tests.support.configs import cell_config
from tests.support.netns import Hosts, netns_unavailable
from tests.support.twosite_checks import assert_equals_reference, assert_outage, outage
from tests.support.twosites import TwoSites


def namespaces_missing() -> str | None:
    """Probed when the first test runs, not at import (tests/conftest.py)."""
    reason = netns_unavailable()
    return None if reason is None else (f"network namespaces are needed for the multi-host "
                                        f"tests: {reason}")


# never silently under CI (root, iproute2 from .ci/run): there it fails (tests/conftest.py)
pytestmark = [pytest.mark.timeout(180), pytest.mark.requires_system(probe=namespaces_missing)]


def config(**overrides):
    return cell_config(lockstep=True, **overrides)


@pytest.mark.slow
def test_lockstep_across_three_hosts_equals_the_loopback_reference(tmp_path):
    cfg = config(**{"run.max_ticks": 1500})
    with Hosts() as hosts:
        sites = TwoSites(hosts, cfg, tmp_path)
        try:
            collector = sites.start()
            finished = wait_all(sites.services(), timeout=120)
        finally:
            codes = sites.close()
        assert finished, sites.logs()
    assert all(code == 0 for code in codes.values()), f"{codes}\n{sites.logs()}"
    assert_equals_reference(collector, cfg)


@pytest.mark.slow
def test_router_outage_sends_both_sides_safe_and_they_reengage(tmp_path):
    cfg = config(**{"run.motion": "free_space", "run.max_ticks": 60000})
    with Hosts() as hosts:
        sites = TwoSites(hosts, cfg, tmp_path)
        try:
            ticks = outage(sites, cfg)
        finally:
            codes = sites.close()
    # Stopped cleanly (SIGTERM), never restarted.
    assert all(code == 0 for code in codes.values()), f"{codes}\n{sites.logs()}"
    assert_outage(sites.collector, cfg, ticks)


def test_hosts_and_their_processes_are_removed_even_when_a_run_fails():
    with pytest.raises(RuntimeError, match="boom"), Hosts() as hosts:
        a, b = hosts.add("fa"), hosts.add("fb")
        addr_a, addr_b = hosts.link(a, b)
        assert (addr_a, addr_b) == ("10.213.1.1", "10.213.1.2")
        sleeper = subprocess.Popen([*hosts.exec_prefix(b), "sh", "-c", "echo up; exec sleep 60"],
                                   stdout=subprocess.PIPE, text=True)
        assert sleeper.stdout.readline() == "up\n"  # running on host b now
        assert sleeper.pid in hosts.pids(b)
        raise RuntimeError("boom")
    assert sleeper.wait(timeout=10) == -signal.SIGKILL
    listed = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout
    assert hosts.tag not in listed

