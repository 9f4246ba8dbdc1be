"""The site link (services/transport/site_link.py): Unix datagrams between a site's loops.

Real sockets between real OS processes; the runtime test checks that a realtime service
puts exactly its site-local streams on the link and that an inbox fed by it decodes,
filters and counts as one fed by Zenoh does.
"""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import uuid

import numpy as np
import pytest

from services.procs.inbox import Inbox
from services.procs.runtime import ServiceRuntime
from services.transport.site_link import SiteLinkPublisher, SiteLinkSource, socket_path
from services.wire import StreamPublisher, torque_msg
from teleop_config.cell import load_config
from teleop_wire import RejectionCounters, TorqueCommand
from tests.support.configs import unique_prefix
from tests.support.transport_fixtures import EVENT_TIMEOUT_S

_SENDER = """
import sys
from services.transport.site_link import SiteLinkPublisher
pub = SiteLinkPublisher(sys.argv[1])
assert pub.wait_matched(10.0)
for i in range(int(sys.argv[2])):
    pub.put(b"msg-%06d" % i)
"""


@pytest.fixture
def link_dir(tmp_path):
    d = tmp_path / "links"
    d.mkdir(mode=0o700)
    return d


def test_datagrams_from_another_process_arrive_whole_and_in_order(link_dir):
    path = socket_path(link_dir, "teleop/cell0/slave/hw/torque_cmd")
    with SiteLinkSource(path) as source:
        # Fewer than the kernel's datagram queue (net.unix.max_dgram_qlen, 10 by default).
        child = subprocess.Popen([sys.executable, "-c", _SENDER, str(path), "8"])
        got = [source.recv() for _ in range(8)]
        assert child.wait(EVENT_TIMEOUT_S) == 0
    assert got == [b"msg-%06d" % i for i in range(8)]
    assert not path.exists()  # the receiver removes its socket file


def test_a_put_without_a_receiver_is_dropped_and_counted(link_dir):
    pub = SiteLinkPublisher(socket_path(link_dir, "p/c/master/hw/joint_state"))
    pub.put(b"lost")
    pub.put(b"lost too")
    assert pub.dropped == 2
    assert not pub.wait_matched(0.05)
    pub.undeclare()


def test_a_full_receiver_queue_drops_without_blocking_the_sender(link_dir):
    path = socket_path(link_dir, "p/c/master/hw/joint_state")
    with SiteLinkSource(path) as source:
        pub = SiteLinkPublisher(path)
        assert pub.wait_matched(EVENT_TIMEOUT_S)
        for _ in range(100_000):  # far beyond the socket's queue
            pub.put(bytes(300))
            if pub.dropped:
                break
        assert pub.dropped >= 1
        assert source.try_recv() == bytes(300)
        pub.undeclare()


def test_a_lockstep_backlog_delivers_every_message_in_order_once_the_receiver_reads(link_dir):
    """The receiver stopped (a frozen controller): what did not fit its queue is kept and
    sent, oldest first, by the first put after it has room again; beyond the backlog the
    oldest kept ones go, counted."""
    path = socket_path(link_dir, "p/c/master/hw/joint_state")
    with SiteLinkSource(path) as source:
        pub = SiteLinkPublisher(path, backlog=20)
        sent = 0
        while not pub._backlog:  # until the kernel's queue is full
            pub.put(b"%06d" % sent)
            sent += 1
            assert sent < 100_000
        for _ in range(29):
            pub.put(b"%06d" % sent)
            sent += 1
        assert pub.dropped == 10 and len(pub._backlog) == 20

        def drain() -> list[bytes]:
            out = []
            while (payload := source.try_recv()) is not None:
                out.append(payload)
            return out

        got = drain()
        pub.put(b"end")  # after the backlog, whatever room the queue has now
        while pub._backlog:
            got += drain()
            pub.flush()
        got += drain()
        assert got[-1] == b"end"
        numbers = [int(p) for p in got[:-1]]
        queued = sent - 30
        assert numbers == [*range(queued), *range(sent - 20, sent)]
        pub.undeclare()


def test_wake_ends_a_blocked_recv_with_the_sources_own_token(link_dir):
    with SiteLinkSource(socket_path(link_dir, "p/c/slave/hw/joint_state")) as source:
        got = []
        t = threading.Thread(target=lambda: got.append(source.recv()))
        t.start()
        source.wake()
        t.join(EVENT_TIMEOUT_S)
        assert not t.is_alive()
        assert source.is_wake(got[0])
        assert not source.is_wake(b"\x00wake" + bytes(12))
        assert source.try_recv() is None


def test_paths_are_private_short_and_one_per_key(tmp_path):
    shared = tmp_path / "shared"
    shared.mkdir(mode=0o755)
    os.chmod(shared, 0o755)
    with pytest.raises(PermissionError, match="private"):
        socket_path(shared, "p/c/master/hw/joint_state")
    d = tmp_path / "new"
    a = socket_path(d, "p1/c/master/hw/joint_state")
    assert oct(d.stat().st_mode & 0o777) == "0o700"
    assert a == socket_path(d, "p1/c/master/hw/joint_state")
    assert a != socket_path(d, "p2/c/master/hw/joint_state")
    assert len(str(a).encode()) < 108  # sun_path


def test_a_restarted_receiver_keeps_its_socket_when_the_old_one_closes(link_dir):
    path = socket_path(link_dir, "p/c/slave/hw/torque_cmd")
    old = SiteLinkSource(path)
    new = SiteLinkSource(path)  # takes the name over, as a restarted service does
    old.undeclare()
    assert path.exists()
    pub = SiteLinkPublisher(path)
    pub.put(b"to the new one")
    assert new.recv() == b"to the new one"
    new.undeclare()
    pub.undeclare()


def _config(link_dir, **extra):
    return load_config(None, {"run.clock": "realtime", "transport.prefix": unique_prefix(),
                              "transport.site_link_dir": str(link_dir), **extra})


def test_a_realtime_service_puts_only_its_site_local_streams_on_the_link(link_dir):
    rt = ServiceRuntime(_config(link_dir), "slave")
    try:
        local = rt.inbox("slave", "hw/joint_state", TorqueCommand, fifo=False)
        peer = rt.inbox("master", "pose", TorqueCommand, fifo=True)
        assert isinstance(local._source, SiteLinkSource)
        assert not isinstance(peer._source, SiteLinkSource)
        assert isinstance(rt.publisher("slave", "hw/torque_cmd")._pub, SiteLinkPublisher)
        assert not isinstance(rt.publisher("slave", "pose")._pub, SiteLinkPublisher)
    finally:
        rt.close()
    zenoh_rt = ServiceRuntime(_config(link_dir, **{"transport.site_link": "zenoh"}), "slave")
    try:
        inbox = zenoh_rt.inbox("slave", "hw/joint_state", TorqueCommand, fifo=False)
        assert not isinstance(inbox._source, SiteLinkSource)
    finally:
        zenoh_rt.close()


def test_a_lockstep_hardware_puts_its_joint_states_on_the_link_and_on_zenoh(link_dir):
    rt = ServiceRuntime(_config(link_dir, **{"run.clock": "sim"}), "slave-hw")
    try:
        both = rt.publisher("slave", "hw/joint_state", zenoh_too=True)._pub
        assert isinstance(both.link, SiteLinkPublisher) and both.link._backlog_max > 0
        assert not isinstance(both.zenoh, SiteLinkPublisher)
        torque = rt.inbox("slave", "hw/torque_cmd", TorqueCommand, fifo=True)
        assert isinstance(torque._source, SiteLinkSource)
    finally:
        rt.close()


def test_an_inbox_on_the_link_decodes_filters_and_counts(link_dir):
    path = socket_path(link_dir, f"{uuid.uuid4().hex}/c/slave/hw/torque_cmd")
    counters = RejectionCounters()
    with SiteLinkSource(path) as source:
        inbox = Inbox(TorqueCommand, counters, fifo=True, expected_sender="c/slave",
                      source=source)
        link = SiteLinkPublisher(path)
        good = StreamPublisher(link, "c/slave")
        forged = StreamPublisher(link, "c/intruder")
        good.put(torque_msg(good, 1, np.ones(7)))
        forged.put(torque_msg(forged, 2, np.full(7, 50.0)))
        link.put(b"\x00garbage")
        good.put(torque_msg(good, 2, np.full(7, 2.0)))
        assert inbox.wait(EVENT_TIMEOUT_S)
        items = []
        while len(items) < 2 and inbox.wait(EVENT_TIMEOUT_S):
            items.extend(inbox.drain())
        link.undeclare()
    assert [m.tick for _, m, _ in items] == [1, 2]
    np.testing.assert_array_equal(items[1][1].tau, np.full(7, 2.0))
    snap = counters.snapshot()
    assert snap["wrong_sender"] == 1 and snap["undecodable"] == 1


@pytest.mark.slow
def test_a_service_that_fails_once_its_session_is_open_exits_and_names_the_cause(tmp_path):
    """A service that raised after opening Zenoh hung for good (zenoh-python's callback
    thread is not a daemon); now it exits 1 with the traceback."""
    shared = tmp_path / "shared"
    shared.mkdir()
    os.chmod(shared, 0o755)  # not private: the site link refuses it, inside the service
    cfg = tmp_path / "cell.json"
    cfg.write_text(_config(shared).model_dump_json())
    proc = subprocess.run([sys.executable, "-m", "services.run", "master", "--config", str(cfg)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 1
    assert "transport.site_link_dir" in proc.stderr and "PermissionError" in proc.stderr
