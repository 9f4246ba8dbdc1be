"""TLS, mutual authentication, access control and user/password with real processes.

A Zenoh router runs in its own process (tests/support/security_peer.py) on a free loopback port with
a TLS-only listener, mTLS and the default cell policy. The test process holds the legitimate
consumers (clients with their own certificates): ``slave`` reads ``master/pose``,
``slave-hw`` reads ``slave/hw/torque_cmd`` and ``master`` reads ``slave/pose``. Publishers and
intruders are separate processes. Negative cases are never "wait and see": after an intruder
has tried, a legitimate publisher sends a control message on the same keys; once that arrived
we allow a bounded grace period for a late intruder message, and none may arrive.
Multicast scouting is off and every module uses its own key prefix.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from pathlib import Path

import pytest

from services.security import (
    DEFAULT_IDENTITIES,
    Grant,
    access_control_overrides,
    default_policy,
    init_certs,
    secure_client_config,
    tls_endpoint,
    tls_identity_overrides,
    usrpwd_overrides,
    write_dictionary,
)
from services.transport import Transport, ZenohConfig
from tests.support.configs import unique_prefix
from tests.support.security_peer import SecurityPeer
from tests.support.transport_fixtures import EVENT_TIMEOUT_S, free_port

pytestmark = [pytest.mark.slow, pytest.mark.timeout(180)]  # a router process per test

#: After the control message arrived, how long a late intruder message is waited for.
GRACE_S = 0.5
INTRUDER_KEYS = ("slave/hw/torque_cmd", "slave/pose")


class PayloadLog:
    """A subscriber sink that remembers payloads and lets a test wait for one."""

    def __init__(self) -> None:
        self.items: list[bytes] = []
        self._cond = threading.Condition()

    def __call__(self, payload: bytes) -> None:
        with self._cond:
            self.items.append(payload)
            self._cond.notify_all()

    def wait_for(self, predicate, timeout: float) -> bool:
        with self._cond:
            return self._cond.wait_for(lambda: any(predicate(p) for p in self.items), timeout)

    def wait_payload(self, payload: bytes, timeout: float = EVENT_TIMEOUT_S) -> bool:
        return self.wait_for(lambda p: p == payload, timeout)

    def wait_prefix(self, prefix: bytes, timeout: float) -> bool:
        return self.wait_for(lambda p: p.startswith(prefix), timeout)


@pytest.fixture(scope="module")
def certs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    directory = tmp_path_factory.mktemp("certs")
    init_certs(directory, [*DEFAULT_IDENTITIES, "visitor"])  # visitor: in no ACL subject
    return directory


@pytest.fixture(scope="module")
def rogue(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Another CA that issued certificates with the *same* names as the real ones."""
    directory = tmp_path_factory.mktemp("rogue")
    init_certs(directory, ["slave", "slave-hw"], ca_name="teleop-ca")
    return directory


class Cell:
    """A router process with a policy, plus the legitimate consumers in this process."""

    def __init__(self, certs: Path, tmp: Path, policy) -> None:
        self.certs, self.prefix = certs, unique_prefix()
        self.endpoint = tls_endpoint("127.0.0.1", free_port())
        policy_file = tmp / "policy.json"
        policy_file.write_text(policy.model_dump_json())
        self.router = SecurityPeer(
            "router", "--listen", self.endpoint, "--certs", str(certs),
            "--prefix", self.prefix, "--policy", str(policy_file),
        )  # fmt: skip
        self.router.expect("READY", timeout=EVENT_TIMEOUT_S)
        self.transports: list[Transport] = []
        self.logs = {
            "master/pose": self._consumer("slave", "master", "pose"),
            "slave/hw/torque_cmd": self._consumer("slave-hw", "slave", "hw/torque_cmd"),
            "slave/pose": self._consumer("master", "slave", "pose"),
            "operator/estop": self._consumer("slave-hw", "operator", "estop"),
        }

    def _consumer(self, identity: str, side: str, stream: str) -> PayloadLog:
        config = secure_client_config(self.certs, identity, [self.endpoint], prefix=self.prefix)
        transport = Transport(config).open()
        self.transports.append(transport)
        log = PayloadLog()
        transport.subscribe(transport.key(side, stream), log)
        return log

    def publisher(self, *args: str, keys=INTRUDER_KEYS, connect: str | None = None):
        key_args = [a for k in keys for a in ("--key", k)]
        return SecurityPeer(
            "publish", "--connect", connect or self.endpoint, "--prefix", self.prefix,
            *key_args, *args,
        )  # fmt: skip

    def close(self) -> None:
        for transport in self.transports:
            transport.close()
        self.router.close()


@pytest.fixture(scope="module")
def cell(certs: Path, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Cell]:
    c = Cell(certs, tmp_path_factory.mktemp("cell"), default_policy())
    yield c
    c.close()


@pytest.fixture(scope="module")
def legit_slave(cell: Cell) -> Iterator[SecurityPeer]:
    """The real slave, publishing control messages on the keys the intruders target."""
    peer = cell.publisher("--certs", str(cell.certs), "--identity", "slave")
    line = peer.expect("READY", timeout=EVENT_TIMEOUT_S)
    assert line.count(":True") == len(INTRUDER_KEYS), line
    yield peer
    peer.close()


def _send_control(cell: Cell, slave: SecurityPeer, tag: str) -> None:
    slave.send(tag)
    slave.expect("PUT", timeout=EVENT_TIMEOUT_S)
    for key in INTRUDER_KEYS:
        assert cell.logs[key].wait_payload(tag.encode()), f"control {tag} lost on {key}"


def test_legitimate_master_pose_reaches_the_slave(cell: Cell) -> None:
    master = cell.publisher(
        "--certs", str(cell.certs), "--identity", "master", "--put", "LEGIT-pose-1",
        keys=["master/pose"],
    )  # fmt: skip
    try:
        assert master.expect("READY", "REFUSED", timeout=EVENT_TIMEOUT_S).startswith("READY")
        master.expect("SENT", timeout=EVENT_TIMEOUT_S)
        assert cell.logs["master/pose"].wait_payload(b"LEGIT-pose-1")
        master.send("LEGIT-pose-2")
        assert cell.logs["master/pose"].wait_payload(b"LEGIT-pose-2")
    finally:
        master.close()


@pytest.mark.parametrize(("identity", "reaches"), [("estop", True), ("master", True),
                                                   ("slave", False), ("recorder", False)])
def test_only_the_operator_side_may_press_the_emergency_stop(cell: Cell, identity: str,
                                                             reaches: bool) -> None:
    """``operator/estop`` (docs/estop.md): the ``estop`` identity of ``teleop estop`` and the
    operator's controller reach the slave's hardware; another identity's put is dropped by
    the router (a stop is safe, but a clear from a compromised slave controller is not)."""
    payload = f"ESTOP-{identity}".encode()
    button = cell.publisher("--certs", str(cell.certs), "--identity", identity, "--put",
                            payload.decode(), "--match-timeout", "5", keys=["operator/estop"])
    try:
        assert button.expect("READY", "REFUSED", timeout=EVENT_TIMEOUT_S).startswith("READY")
        button.expect("SENT", timeout=EVENT_TIMEOUT_S)
        if reaches:
            assert cell.logs["operator/estop"].wait_payload(payload)
        else:
            assert not cell.logs["operator/estop"].wait_payload(payload, GRACE_S)
    finally:
        button.close()


def _intruder_args(case: str, certs: Path, rogue: Path, cell: Cell) -> tuple[list[str], str]:
    """Arguments and connect endpoint of each intruder."""
    ca = str(certs / "ca.pem")  # the CA certificate is public: intruders have it
    tcp = cell.endpoint.replace("tls/", "tcp/", 1)
    return {
        "other-identity": (["--certs", str(certs), "--identity", "recorder"], cell.endpoint),
        "unlisted-identity": (["--certs", str(certs), "--identity", "visitor"], cell.endpoint),
        "rogue-ca": (["--certs", str(rogue), "--identity", "slave", "--ca", ca], cell.endpoint),
        "no-certificate": (["--ca", ca, "--no-cert", "--no-mtls"], cell.endpoint),
        "plain-tcp": ([], tcp),
    }[case]


@pytest.mark.parametrize(
    ("case", "expected"),
    [
        ("other-identity", "READY"),  # TLS accepted (same CA), then the ACL drops its puts
        ("unlisted-identity", "READY"),  # same CA, a CN no subject names: default deny
        ("rogue-ca", "REFUSED"),
        ("no-certificate", "REFUSED"),
        ("plain-tcp", "REFUSED"),
    ],
)
@pytest.mark.slow
def test_intruder_cannot_command_the_slave(
    case: str, expected: str, cell: Cell, certs: Path, rogue: Path, legit_slave: SecurityPeer
) -> None:
    args, endpoint = _intruder_args(case, certs, rogue, cell)
    payload = f"INTRUDER-{case}"
    # An identity in no subject is told of no subscriber (egress declarations are denied too),
    # so waiting for a match would only time out.
    wait = "1" if case == "unlisted-identity" else "5"
    intruder = cell.publisher(*args, "--put", payload, "--match-timeout", wait, connect=endpoint)
    try:
        line = intruder.expect("READY", "REFUSED", timeout=EVENT_TIMEOUT_S)
        assert line.split()[0] == expected, f"{line}; {intruder.diagnostics()}"
        if case == "other-identity":
            # Its client did see the subscribers, so its puts left the process: the router's
            # access control, not the intruder's own filtering, is what must drop them.
            assert line.count(":True") == len(INTRUDER_KEYS), line
        if case == "unlisted-identity":
            assert ":True" not in line, line
        if expected == "READY":
            intruder.expect("SENT", timeout=EVENT_TIMEOUT_S)
        else:
            assert intruder.proc.wait(timeout=EVENT_TIMEOUT_S) == 3
        _send_control(cell, legit_slave, f"CONTROL-{case}")
        for key in INTRUDER_KEYS:
            assert not cell.logs[key].wait_prefix(b"INTRUDER", GRACE_S), (key, cell.logs[key])
    finally:
        intruder.close()


def test_acl_is_what_stops_the_other_identity(certs: Path, tmp_path: Path) -> None:
    """Control experiment: grant the recorder the slave's keys and the same intruder gets in
    (so the negative cases above fail for the reason they claim)."""
    widened = default_policy(
        extra_grants=[
            Grant(subject="recorder", publish=list(INTRUDER_KEYS), liveliness=["slave/**"])
        ]
    )
    open_cell = Cell(certs, tmp_path, widened)
    watcher = open_cell.transports[0].watch_presence()
    intruder = open_cell.publisher(
        "--certs", str(certs), "--identity", "recorder", "--put", "INTRUDER-allowed",
        "--presence", "slave/impostor",
    )  # fmt: skip
    try:
        assert intruder.expect("READY", "REFUSED", timeout=EVENT_TIMEOUT_S).startswith("READY")
        for key in INTRUDER_KEYS:
            assert open_cell.logs[key].wait_payload(b"INTRUDER-allowed"), key
        assert watcher.wait_for(["slave/impostor"], timeout=EVENT_TIMEOUT_S), watcher.alive
    finally:
        intruder.close()
        open_cell.close()


def test_presence_cannot_be_spoofed(cell: Cell) -> None:
    """The recorder may not declare a token on the slave's side; the master may on its own."""
    watcher = cell.transports[0].watch_presence()  # the slave's session
    impostor = cell.publisher(
        "--certs", str(cell.certs), "--identity", "recorder", "--presence", "slave/impostor",
        keys=[],
    )  # fmt: skip
    master = None
    try:
        assert impostor.expect("READY", "REFUSED", timeout=EVENT_TIMEOUT_S).startswith("READY")
        master = cell.publisher(
            "--certs", str(cell.certs), "--identity", "master", "--presence", "master/control",
            keys=[],
        )  # fmt: skip
        assert master.expect("READY", "REFUSED", timeout=EVENT_TIMEOUT_S).startswith("READY")
        assert watcher.wait_for(["master/control"], timeout=EVENT_TIMEOUT_S), watcher.alive
        assert not watcher.wait_for(["slave/impostor"], timeout=GRACE_S), watcher.alive
    finally:
        impostor.close()
        if master is not None:
            master.close()
        watcher.close()


# --------------------------------------------------------------------------- direct peer links


@pytest.mark.parametrize("peer_acl", [False, True], ids=["no-acl-on-peer", "acl-on-peer"])
def test_router_acl_does_not_protect_a_listening_peer(certs: Path, peer_acl: bool) -> None:
    """A peer that listens accepts any CA-signed identity directly, bypassing the router:
    only access control in that peer's own config protects it."""
    prefix = unique_prefix()
    endpoint = tls_endpoint("127.0.0.1", free_port())
    overrides = tls_identity_overrides(certs, "slave-hw", listen=True)
    if peer_acl:
        overrides.update(access_control_overrides(default_policy(), prefix=prefix))
    config = ZenohConfig(mode="peer", listen=[endpoint], prefix=prefix, json5_overrides=overrides)
    peers: list[SecurityPeer] = []

    def direct(identity: str, *extra: str) -> SecurityPeer:
        peers.append(SecurityPeer(
            "publish", "--mode", "peer", "--connect", endpoint, "--prefix", prefix,
            "--certs", str(certs), "--identity", identity, "--key", "slave/hw/torque_cmd",
            *extra,
        ))  # fmt: skip
        return peers[-1]

    with Transport(config) as transport:
        log = PayloadLog()
        transport.subscribe(transport.key("slave", "hw/torque_cmd"), log)
        try:
            intruder = direct("recorder", "--put", "INTRUDER-direct")
            assert ":True" in intruder.expect("READY", "REFUSED", timeout=EVENT_TIMEOUT_S)
            intruder.expect("SENT", timeout=EVENT_TIMEOUT_S)
            if not peer_acl:
                assert log.wait_payload(b"INTRUDER-direct")
                return
            slave = direct("slave", "--put", "CONTROL-direct")
            assert ":True" in slave.expect("READY", "REFUSED", timeout=EVENT_TIMEOUT_S)
            assert log.wait_payload(b"CONTROL-direct")
            assert not log.wait_prefix(b"INTRUDER", GRACE_S), log.items
        finally:
            for peer in peers:
                peer.close()


# --------------------------------------------------------------------------- user/password


@pytest.fixture(scope="module")
def usrpwd_cell(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[str, str, PayloadLog]]:
    """A router on plain TCP with a password dictionary and the policy by user names."""
    tmp = tmp_path_factory.mktemp("usrpwd")
    users = write_dictionary(tmp / "users.txt", {"master": "pw-master", "slave": "pw-slave"})
    policy_file = tmp / "policy.json"
    policy_file.write_text(default_policy("usrpwd").model_dump_json())
    prefix, endpoint = unique_prefix(), f"tcp/127.0.0.1:{free_port()}"
    router = SecurityPeer(
        "router", "--listen", endpoint, "--prefix", prefix, "--dictionary", str(users),
        "--policy", str(policy_file),
    )  # fmt: skip
    router.expect("READY", timeout=EVENT_TIMEOUT_S)
    config = ZenohConfig(
        mode="client", connect=[endpoint], prefix=prefix,
        json5_overrides=usrpwd_overrides("slave", "pw-slave"),
    )  # fmt: skip
    log = PayloadLog()
    with Transport(config) as transport:
        transport.subscribe(transport.key("master", "pose"), log)
        yield prefix, endpoint, log
    router.close()


@pytest.mark.parametrize(
    ("credentials", "expected"),
    [
        (["--user", "master", "--password", "pw-master"], "READY"),
        (["--user", "master", "--password", "wrong"], "REFUSED"),
        (["--user", "eve", "--password", "pw-master"], "REFUSED"),
        (["--user", "slave", "--password", "pw-master"], "REFUSED"),  # another user's password
        ([], "REFUSED"),
    ],
    ids=["correct", "wrong-password", "unknown-user", "swapped", "none"],
)
def test_user_password(credentials: list[str], expected: str, usrpwd_cell) -> None:
    prefix, endpoint, log = usrpwd_cell
    tag = f"USRPWD-{len(log.items)}-{expected}"
    peer = SecurityPeer(
        "publish", "--connect", endpoint, "--prefix", prefix, "--key", "master/pose",
        "--put", tag, *credentials,
    )  # fmt: skip
    try:
        line = peer.expect("READY", "REFUSED", timeout=EVENT_TIMEOUT_S)
        assert line.split()[0] == expected, f"{line}; {peer.diagnostics()}"
        if expected == "READY":
            assert log.wait_payload(tag.encode())
    finally:
        peer.close()
