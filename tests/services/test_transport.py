"""services.transport: config, keys, QoS, mailboxes, and real Zenoh sessions across processes.

Multi-process tests run tests/support/transport_peer.py in its own OS process, peer to peer on
loopback (the test listens on a free TCP port, the peer connects), multicast scouting off and
a unique key prefix per test module, so parallel or repeated runs never see each other.
Every wait is on an event with a timeout; nothing sleeps.
"""

from __future__ import annotations

import json
import threading

import pytest
import zenoh
from pydantic import ValidationError

from services.transport import (
    CONTROL,
    STATUS,
    TELEMETRY,
    FifoMailbox,
    KeySpace,
    LatestMailbox,
    StreamKey,
    Transport,
    ZenohConfig,
    build_key,
    parse_key,
    qos_for_stream,
    to_zenoh_config,
)
from tests.support.configs import unique_prefix
from tests.support.transport_fixtures import EVENT_TIMEOUT_S, PeerProcess, loopback_endpoint

pytestmark = pytest.mark.timeout(120)


# --------------------------------------------------------------------------- config


def test_config_defaults_are_loopback_peer_without_multicast():
    conf = to_zenoh_config(ZenohConfig())
    assert json.loads(conf.get_json("mode")) == "peer"
    assert json.loads(conf.get_json("listen/endpoints")) == ["tcp/127.0.0.1:0"]
    assert json.loads(conf.get_json("connect/endpoints")) == []
    assert json.loads(conf.get_json("scouting/multicast/enabled")) is False
    assert json.loads(conf.get_json("scouting/gossip/enabled")) is True
    # zenoh 1.x turns it on by default; off here (see ZenohConfig.shared_memory)
    assert json.loads(conf.get_json("transport/shared_memory/enabled")) is False


def test_config_fields_reach_zenoh_config():
    cfg = ZenohConfig(
        mode="router",
        listen=["tcp/0.0.0.0:7447", "udp/[::1]:7448"],
        connect=["tls/router.example.org:7447"],
        multicast_scouting=True,
        shared_memory=True,
        json5_overrides={"transport/link/tx/lease": 3000},
    )
    conf = to_zenoh_config(cfg)
    assert json.loads(conf.get_json("transport/shared_memory/enabled")) is True
    assert json.loads(conf.get_json("mode")) == "router"
    assert json.loads(conf.get_json("listen/endpoints")) == cfg.listen
    assert json.loads(conf.get_json("connect/endpoints")) == cfg.connect
    assert json.loads(conf.get_json("scouting/multicast/enabled")) is True
    assert json.loads(conf.get_json("transport/link/tx/lease")) == 3000


@pytest.mark.parametrize(
    ("fields", "field"),
    [
        ({"listen": ["tcp/127.0.0.1"]}, "listen"),  # no port
        ({"listen": ["127.0.0.1:7447"]}, "listen"),  # no protocol
        ({"connect": ["carrier-pigeon/host:1"]}, "connect"),
        ({"connect": ["tcp/host:70000"]}, "connect"),
        ({"mode": "server"}, "mode"),
        ({"cell": "cell/1"}, "cell"),
        ({"cell": "cell*"}, "cell"),
        ({"cell": "$cell"}, "cell"),
        ({"cell": "c#"}, "cell"),
        ({"cell": "c?"}, "cell"),
        ({"cell": ""}, "cell"),
        ({"prefix": "te*leop"}, "prefix"),
        ({"prefix": "a//b"}, "prefix"),
        ({"json5_overrides": {"no/such/key": 1}}, "json5_overrides"),
        ({"json5_overrides": {"transport/link/tx/lease": "soon"}}, "json5_overrides"),
        ({"multicast": True}, "multicast"),  # extra="forbid"
    ],
)
def test_config_error_names_the_field(fields, field):
    with pytest.raises(ValidationError) as info:
        ZenohConfig(**fields)
    locs = [err["loc"] for err in info.value.errors()]
    assert (field,) in locs, locs


def test_client_must_connect_and_must_not_listen():
    with pytest.raises(ValidationError, match="listen"):
        ZenohConfig(mode="client", listen=["tcp/127.0.0.1:7447"], connect=["tcp/r:7447"])
    with pytest.raises(ValidationError, match="connect"):
        ZenohConfig(mode="client")
    assert ZenohConfig(mode="client", connect=["tcp/r:7447"]).effective_listen == []


# --------------------------------------------------------------------------- keys


@pytest.mark.parametrize("stream", ["hw/joint_state", "hw/torque_cmd", "pose", "status", "clock"])
@pytest.mark.parametrize("side", ["master", "slave", "operator", "system"])
def test_key_build_parse_round_trip(side, stream):
    key = build_key(side, stream, cell="cell7", prefix="test-abc")
    assert key == f"test-abc/cell7/{side}/{stream}"
    assert parse_key(key, prefix="test-abc") == StreamKey("test-abc", "cell7", side, stream)


def test_multi_chunk_prefix_and_presence_keys():
    space = KeySpace(prefix="lab/teleop", cell="c1")
    assert space.key("master", "pose").expr == "lab/teleop/c1/master/pose"
    presence = space.presence_key("slave", "hw")
    assert presence.expr == "lab/teleop/c1/slave/presence/hw" and presence.is_presence
    assert zenoh.KeyExpr(space.presence_pattern).intersects(presence.expr)
    assert space.parse("lab/teleop/c1/slave/hw/joint_state").stream == "hw/joint_state"


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda: build_key("robot", "pose"), "side"),
        (lambda: build_key("master", "pose", cell="a/b"), "cell"),
        (lambda: build_key("master", "po*se"), "stream"),
        (lambda: build_key("master", "hw//x"), "stream"),
        (lambda: parse_key("other/cell0/master/pose"), "key"),
        (lambda: parse_key("teleop/cell0/master"), "key"),
        (lambda: parse_key("teleop/cell0/robot/pose"), "key"),
        (lambda: KeySpace(cell="c1").parse("teleop/c2/master/pose"), "key"),
        (lambda: KeySpace().presence_key("slave", "a/b"), "service"),
    ],
)
def test_bad_keys_raise_naming_the_part(call, name):
    with pytest.raises(ValueError, match=f"^{name}"):
        call()


# --------------------------------------------------------------------------- QoS


def test_qos_presets_by_stream_class():
    for stream in ("hw/joint_state", "hw/torque_cmd", "pose", "clock", "hw/joint_state/raw"):
        assert qos_for_stream(stream) is CONTROL
    assert qos_for_stream("status") is STATUS
    assert qos_for_stream("telemetry/loop") is TELEMETRY
    assert CONTROL.express and CONTROL.priority == zenoh.Priority.REAL_TIME
    for preset in (CONTROL, STATUS, TELEMETRY, qos_for_stream("other")):
        assert preset.congestion_control == zenoh.CongestionControl.DROP
    assert TELEMETRY.priority not in (zenoh.Priority.REAL_TIME, zenoh.Priority.INTERACTIVE_HIGH)


# --------------------------------------------------------------------------- mailboxes


def test_latest_mailbox_keeps_newest_and_counts_overwrites():
    box = LatestMailbox()
    assert box.take() is None and not box.wait(0.0)
    for item in (b"a", b"b", b"c"):
        box.put(item)
    assert box.overwritten == 2 and box.received == 3 and len(box) == 1
    assert box.wait(0.0)
    assert box.take() == b"c"
    assert box.take() is None and not box.wait(0.01)
    assert box.peek() == b"c"


def test_fifo_mailbox_drops_oldest_on_overflow_and_counts():
    box = FifoMailbox(maxlen=3)
    for i in range(5):
        box(i)  # a mailbox is a callback
    assert box.dropped == 2 and box.received == 5 and len(box) == 3
    assert box.take() == 2
    assert box.drain() == [3, 4]
    assert box.get(0.01) is None


def test_fifo_mailbox_rejects_bad_maxlen():
    with pytest.raises(ValueError, match="maxlen"):
        FifoMailbox(maxlen=0)


def test_mailbox_wait_is_woken_by_a_put_from_another_thread():
    box = FifoMailbox(maxlen=8)
    started = threading.Event()

    def producer():
        started.wait(EVENT_TIMEOUT_S)
        for i in range(4):
            box.put(i)

    thread = threading.Thread(target=producer)
    thread.start()
    started.set()
    assert box.wait_received(4, EVENT_TIMEOUT_S)
    thread.join(EVENT_TIMEOUT_S)
    assert box.drain() == [0, 1, 2, 3]


def test_mailbox_close_wakes_waiters_with_nothing():
    box = LatestMailbox()
    result = []
    thread = threading.Thread(target=lambda: result.append(box.wait(EVENT_TIMEOUT_S)))
    thread.start()
    box.close()
    thread.join(EVENT_TIMEOUT_S)
    assert result == [False]


# --------------------------------------------------------------------------- one process


@pytest.fixture
def local_transport():
    with Transport(ZenohConfig(prefix=unique_prefix())) as transport:
        yield transport


def test_publisher_uses_the_stream_preset(local_transport):
    pub = local_transport.publisher(local_transport.key("master", "hw/torque_cmd"))
    assert pub.qos is CONTROL
    assert pub._pub.priority == zenoh.Priority.REAL_TIME
    assert pub._pub.congestion_control == zenoh.CongestionControl.DROP
    tele = local_transport.publisher(local_transport.key("master", "telemetry"))
    assert tele._pub.priority == TELEMETRY.priority


def test_subscribe_delivers_bytes_with_key_and_survives_a_faulty_sink(local_transport):
    tr = local_transport
    box = FifoMailbox(maxlen=16)
    after_fault = FifoMailbox(maxlen=16)

    def faulty(payload: bytes) -> None:
        if payload == b"one":
            raise RuntimeError("sink bug")
        after_fault.put(payload)

    sub_all = tr.subscribe(f"{tr.keys.cell_pattern}", box, with_key=True)
    sub_bad = tr.subscribe(tr.key("slave", "status"), faulty)
    pub = tr.publisher(tr.key("slave", "status"))
    pub.put(b"one")
    pub.put(b"two")
    assert box.wait_received(2, EVENT_TIMEOUT_S)
    status_key = tr.key("slave", "status").expr
    assert box.drain() == [(status_key, b"one"), (status_key, b"two")]
    # Samples of one subscriber are delivered in order: "two" arrives after "one" failed.
    assert after_fault.get(EVENT_TIMEOUT_S) == b"two"
    assert sub_bad.errors == 1
    sub_all.undeclare()
    sub_bad.undeclare()


def test_keys_outside_the_prefix_are_refused(local_transport):
    with pytest.raises(ValueError, match="outside"):
        local_transport.publisher("teleop/cell0/master/pose")
    with pytest.raises(ValueError, match="outside"):
        local_transport.subscribe("**", FifoMailbox())
    with pytest.raises(TypeError, match="sink"):
        local_transport.subscribe(local_transport.key("master", "pose"), "not callable")


def test_closed_transport_refuses_use():
    transport = Transport(ZenohConfig(prefix=unique_prefix()))
    with pytest.raises(RuntimeError, match="not open"):
        transport.publisher(transport.key("master", "pose"))


def test_peers_behind_one_hub_mesh_by_gossip_and_survive_the_hub():
    """Peers do not route for each other: B reaches C over the direct link gossip made."""
    prefix, hub_endpoint = unique_prefix(), loopback_endpoint()
    with (
        Transport(ZenohConfig(prefix=prefix, listen=[hub_endpoint])) as hub,
        Transport(ZenohConfig(prefix=prefix, connect=[hub_endpoint])) as b,
        Transport(ZenohConfig(prefix=prefix, connect=[hub_endpoint])) as c,
    ):
        box = FifoMailbox(maxlen=8)
        c.subscribe(c.key("slave", "pose"), box)
        pub = b.publisher(b.key("slave", "pose"))
        assert pub.wait_matched(EVENT_TIMEOUT_S)
        pub.put(b"via mesh")
        assert box.get(EVENT_TIMEOUT_S) == b"via mesh"
        assert c.zid in b.peers()
        hub.close()  # closing twice (again on leaving the block) is harmless
        pub.put(b"hub gone")
        assert box.get(EVENT_TIMEOUT_S) == b"hub gone"


def test_client_and_peer_meet_through_a_router():
    prefix, router_endpoint = unique_prefix(), loopback_endpoint()
    with (
        Transport(ZenohConfig(mode="router", prefix=prefix, listen=[router_endpoint])) as router,
        Transport(ZenohConfig(mode="client", prefix=prefix, connect=[router_endpoint])) as a,
        Transport(ZenohConfig(prefix=prefix, connect=[router_endpoint], listen=[])) as b,
    ):
        box = FifoMailbox(maxlen=8)
        b.subscribe(b.key("slave", "pose"), box)
        token = b.declare_presence("slave", "hw")
        assert a.watch_presence().wait_for(["slave/hw"], EVENT_TIMEOUT_S)
        pub = a.publisher(a.key("slave", "pose"))
        assert pub.wait_matched(EVENT_TIMEOUT_S)
        pub.put(b"routed")
        assert box.get(EVENT_TIMEOUT_S) == b"routed"
        assert [str(z) for z in a.session.info.routers_zid()] == [router.zid]
        token.undeclare()


# --------------------------------------------------------------------------- processes


class EchoPair:
    """A listening Transport in this process and an echo peer process connected to it."""

    def __init__(self) -> None:
        self.prefix = unique_prefix()
        self.endpoint = loopback_endpoint()
        self.joined = FifoMailbox(maxlen=16)
        self.left = FifoMailbox(maxlen=16)
        self.transport = Transport(ZenohConfig(prefix=self.prefix, listen=[self.endpoint]))
        self.transport.open()
        self.watcher = self.transport.watch_presence(on_join=self.joined, on_leave=self.left)
        self.peers: list[PeerProcess] = []

    def spawn(self, service: str = "echo") -> PeerProcess:
        peer = PeerProcess(self.prefix, self.endpoint, service)
        self.peers.append(peer)
        if not self.watcher.wait_for([peer.name], EVENT_TIMEOUT_S):
            peer.close()
            pytest.fail(f"peer never announced itself: {peer.diagnostics()}")
        return peer

    def close(self) -> None:
        for peer in self.peers:
            peer.close()
        self.transport.close()


@pytest.fixture(scope="module")
def echo_pair():
    pair = EchoPair()
    try:
        yield pair, pair.spawn("echo")
    finally:
        pair.close()


@pytest.fixture
def fresh_pair():
    pair = EchoPair()
    try:
        yield pair
    finally:
        pair.close()


def test_presence_join_of_a_peer_process(echo_pair):
    pair, peer = echo_pair
    assert peer.name in pair.watcher.alive
    assert pair.joined.get(EVENT_TIMEOUT_S) == peer.name  # the on_join callback ran
    assert not pair.watcher.wait_for(["slave/nobody"], 0.05)
    assert pair.watcher.missing(["slave/nobody", peer.name]) == {"slave/nobody"}


def test_ping_pong_between_processes(echo_pair):
    pair, _ = echo_pair
    tr = pair.transport
    replies = FifoMailbox(maxlen=64)
    sub = tr.subscribe(tr.key("slave", "pose"), replies)
    ping = tr.publisher(tr.key("master", "pose"))
    assert ping.wait_matched(EVENT_TIMEOUT_S), "echo subscriber never matched"
    for seq in range(20):
        payload = seq.to_bytes(4, "little") + b"\x00\xff" * 8
        ping.put(payload)
        assert replies.get(EVENT_TIMEOUT_S) == payload
    assert replies.dropped == 0
    sub.undeclare()
    ping.close()


def test_different_prefixes_do_not_see_each_other(echo_pair):
    pair, _ = echo_pair
    other_prefix = unique_prefix()
    config = ZenohConfig(prefix=other_prefix, connect=[pair.endpoint])
    with Transport(config) as other:
        # Positive control: `other` does see the echo peer's subscriber under its own prefix.
        probe = other.session.declare_publisher(pair.transport.key("master", "pose").expr)
        matched = threading.Event()
        listener = probe.declare_matching_listener(lambda s: s.matching and matched.set())
        assert probe.matching_status.matching or matched.wait(EVENT_TIMEOUT_S)
        listener.undeclare()
        # ... but nothing subscribes the same stream under the other prefix.
        ping_other = other.publisher(other.key("master", "pose"))
        assert not ping_other.matched
        # Data path: pings under the other prefix are never echoed, pings under ours are.
        echoes_other = FifoMailbox(maxlen=8)
        other.subscribe(other.key("slave", "pose"), echoes_other)
        echoes_ours = FifoMailbox(maxlen=8)
        pair.transport.subscribe(pair.transport.key("slave", "pose"), echoes_ours)
        for _ in range(3):
            ping_other.put(b"other")
        ours = pair.transport.publisher(pair.transport.key("master", "pose"))
        assert ours.wait_matched(EVENT_TIMEOUT_S)
        ours.put(b"ours")
        assert echoes_ours.get(EVENT_TIMEOUT_S) == b"ours"
        assert echoes_ours.take() is None and echoes_other.received == 0
        assert not other.watch_presence().wait_for(["slave/echo"], 0.05)


def test_presence_leave_when_peer_is_killed(fresh_pair):
    pair = fresh_pair
    peer = pair.spawn("victim")
    assert pair.joined.get(EVENT_TIMEOUT_S) == peer.name
    peer.kill()
    assert peer.proc.returncode == -9
    assert pair.watcher.wait_gone([peer.name], EVENT_TIMEOUT_S), "leave not seen"
    assert pair.left.get(EVENT_TIMEOUT_S) == peer.name


def test_presence_leave_on_clean_exit(fresh_pair):
    pair = fresh_pair
    peer = pair.spawn("polite")
    assert peer.stop() == 0, peer.diagnostics()
    assert pair.watcher.wait_gone([peer.name], EVENT_TIMEOUT_S)
    assert pair.left.get(EVENT_TIMEOUT_S) == peer.name
    assert pair.watcher.leaves == 1 and pair.watcher.joins == 1


def test_the_single_worker_runtime_is_not_inherited_by_child_processes(monkeypatch):
    """A peer session picks the single-worker runtime for this process only: routers that a
    test process starts afterwards must keep Zenoh's pools (a router with one worker
    stopped reading its sockets in tests/system/test_netns.py, after an earlier test's peer)."""
    import os
    import subprocess
    import sys

    monkeypatch.delenv("ZENOH_RUNTIME", raising=False)
    with Transport(ZenohConfig()):
        child = subprocess.run([sys.executable, "-c",
                                "import os; print(os.environ.get('ZENOH_RUNTIME'))"],
                               capture_output=True, text=True, check=True)
    assert child.stdout.strip() == "None"
    assert "ZENOH_RUNTIME" not in os.environ
    monkeypatch.setenv("ZENOH_RUNTIME", "(app: (worker_threads: 2))")  # the user's wins
    with Transport(ZenohConfig()):
        assert os.environ["ZENOH_RUNTIME"] == "(app: (worker_threads: 2))"
