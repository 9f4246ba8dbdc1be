"""Two sites and a router host on one machine, in network namespaces (a multi-host test).

Hosts (namespaces) and cables (veth pairs)::

    <tag>-op  10.213.1.2 ── 10.213.1.1  <tag>-rtr  10.213.2.1 ── 10.213.2.2  <tag>-rm
    site router (lo:7447 + .1.2:7447)   central router (.1.1, .2.1:7447)    site router
    master-hw, master: clients of       collectors: clients of each site    slave, slave-hw
    tcp/127.0.0.1:7447                  router (telemetry of that site)

No host forwards IP, so the only path between the sites is the central router (Zenoh).
The collectors run on the router host and reach each site's router directly, so telemetry
keeps arriving while the central router is stopped. ``python -m tests.support.twosites``
runs the demo this way and prints the comparison with the loopback reference.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from services.deployment.collect import Collector, CollectorProcess, telemetry_pattern
from services.deployment.launch import (
    Proc,
    router_argv,
    service_argv,
    spawn,
    stop_all,
    wait_all,
    write_config,
)
from services.deployment.topology import client_of, router_of
from services.local import run_reference
from teleop_config.cell import load_config
from tests.support.netns import Hosts

__all__ = ["PORT", "TwoSites"]

PORT = 7447
SITES = {"op": ("master", ("master-hw", "master")), "rm": ("slave", ("slave", "slave-hw"))}


class TwoSites:
    """The hosts, configs and processes of one deployment; :meth:`close` stops them all."""

    def __init__(self, hosts: Hosts, config, workdir: str | Path, echo=None) -> None:
        self.hosts, self.config, self.echo = hosts, config, echo
        self.dir = Path(workdir)
        self.ns = {name: hosts.add(name) for name in ("rtr", "op", "rm")}
        self.addr: dict[str, tuple[str, str]] = {
            site: hosts.link(self.ns["rtr"], self.ns[site]) for site in ("op", "rm")
        }  # site -> (router-host address, site address)
        central = [f"tcp/{self.addr[s][0]}:{PORT}" for s in ("op", "rm")]
        self.paths = {"central": write_config(self.dir / "central.json",
                                              router_of(config, central))}
        for site in ("op", "rm"):
            up, own = self.addr[site]
            self.paths[f"{site}-router"] = write_config(
                self.dir / f"{site}-router.json",
                router_of(config, [f"tcp/127.0.0.1:{PORT}", f"tcp/{own}:{PORT}"],
                          [f"tcp/{up}:{PORT}"]))
            self.paths[site] = write_config(self.dir / f"{site}.json",
                                            client_of(config, f"tcp/127.0.0.1:{PORT}"))
            self.paths[f"{site}-collector"] = write_config(
                self.dir / f"{site}-collector.json", client_of(config, f"tcp/{own}:{PORT}"))
        self.procs: dict[str, Proc] = {}
        self.collector: Collector | None = None
        self._collectors: list[CollectorProcess] = []

    def _prefix(self, host: str) -> list[str]:
        return self.hosts.exec_prefix(self.ns[host])

    def _router(self, key: str, host: str, name: str, timeout: float) -> Proc:
        proc = spawn(name, router_argv(self.paths[key], name), prefix_cmd=self._prefix(host),
                     echo=self.echo)
        self.procs[name] = proc
        if not proc.wait_line("listening on", timeout):
            raise RuntimeError(f"{name} did not start:\n" + "\n".join(proc.tail()))
        return proc

    # -- life cycle ------------------------------------------------------------------------
    def start_router(self, timeout: float = 20.0) -> Proc:
        """The central router on the router host (again, after :meth:`stop_router`)."""
        return self._router("central", "rtr", "router", timeout)

    def stop_router(self) -> int:
        """Stop the central router (SIGTERM): the sites lose each other."""
        return self.procs["router"].stop()

    def start(self, timeout: float = 20.0) -> Collector:
        """Routers, collectors, then the four services; returns the cell's collector."""
        self.start_router(timeout)
        for site in ("op", "rm"):
            self._router(f"{site}-router", site, f"{site}-router", timeout)
        self.collector = Collector(self.config)
        for site, (side, _) in SITES.items():
            col = CollectorProcess(self.collector, str(self.paths[f"{site}-collector"]),
                                   prefix_cmd=self._prefix("rtr"),
                                   patterns=[telemetry_pattern(self.config, side)])
            self._collectors.append(col)
            if not col.ready.wait(timeout):
                raise RuntimeError(f"collector of {site} not ready: {col.errors[-5:]}")
        for site, (_, names) in SITES.items():
            for name in names:
                self.procs[name] = spawn(name, service_argv(name, self.paths[site]),
                                         prefix_cmd=self._prefix(site), echo=self.echo)
        return self.collector

    def services(self) -> list[Proc]:
        return [self.procs[n] for _, names in SITES.values() for n in names if n in self.procs]

    def logs(self, n: int = 20) -> str:
        return "\n".join(line for p in self.procs.values() for line in p.tail(n))

    def close(self) -> dict[str, int]:
        """Stop the services first (their last telemetry), then collectors and routers."""
        codes = stop_all(self.services())
        if self.collector is not None:
            self.collector.drain(timeout=1.0)
        for col in self._collectors:
            col.close()
        # One router at a time: a zenoh router whose neighbours close at the very moment it
        # closes itself has hung in its close (>10 s) in 2 of ~25 runs here.
        for name, proc in self.procs.items():
            if name not in codes:
                codes[name] = proc.stop(timeout=10.0)
        return codes


def main(argv: list[str] | None = None) -> int:
    """Run the demo over two namespaced sites and compare it with the reference."""
    parser = argparse.ArgumentParser(prog="python -m tests.support.twosites")
    parser.add_argument("--config", default=None)
    parser.add_argument("--max-ticks", type=int, default=1500)
    parser.add_argument("--logs", action="store_true")
    args = parser.parse_args(argv)
    config = load_config(args.config, {"run.max_ticks": args.max_ticks})
    with Hosts() as hosts, tempfile.TemporaryDirectory(prefix="teleop-sites-") as tmp:
        sites = TwoSites(hosts, config, tmp, echo=print if args.logs else None)
        try:
            collector = sites.start()
            finished = wait_all(sites.services(), timeout=600)
        finally:
            codes = sites.close()
    diff = collector.records().equal(run_reference(config).records)
    print(f"finished: {finished}, exit codes: {codes}")
    print("records equal the loopback reference" if not diff else f"differ: {diff[:5]}")
    return 0 if finished and not diff else 1


if __name__ == "__main__":
    sys.exit(main())
