"""Polled subscriptions and the inboxes built on them, over real Zenoh sessions on loopback.

Two sessions peer to peer (multicast off, unique prefix): the subscriber's samples are kept
by Zenoh and taken by the test thread; the wake-up token never leaves its session; an
inbox's wait ends on a sample, on a timeout (through the runtime's waker) or on a closed
session, and a remote empty payload is a counted malformed message, not a wake-up.
"""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from services.procs.inbox import Inbox
from services.transport import FifoMailbox, Transport, ZenohConfig
from services.wire import StreamPublisher, torque_msg
from teleop_wire import RejectionCounters, TorqueCommand
from tests.support.configs import unique_prefix
from tests.support.transport_fixtures import EVENT_TIMEOUT_S, loopback_endpoint

pytestmark = pytest.mark.timeout(120)


@pytest.fixture
def pair():
    prefix, endpoint = unique_prefix(), loopback_endpoint()
    with (
        Transport(ZenohConfig(prefix=prefix, listen=[endpoint])) as a,
        Transport(ZenohConfig(prefix=prefix, connect=[endpoint], listen=[])) as b,
    ):
        yield a, b


def _matched_pub(tr, key):
    pub = tr.publisher(key)
    assert pub.wait_matched(EVENT_TIMEOUT_S)
    return pub


def _recv_until(sub, count: int) -> list[bytes]:
    """Block in ``recv()`` for ``count`` payloads; a wake-up after EVENT_TIMEOUT_S ends it."""
    got = []
    timer = threading.Timer(EVENT_TIMEOUT_S, sub.wake)
    timer.start()
    try:
        while len(got) < count:
            payload = sub.recv()
            if payload is None or sub.is_wake(payload):
                break
            got.append(payload)
    finally:
        timer.cancel()
    return got


def test_polled_samples_arrive_in_order_and_the_ring_drops_the_oldest(pair):
    a, b = pair
    key = b.key("slave", "hw/joint_state")
    small = b.subscribe_polled(key, capacity=4)
    big = b.subscribe_polled(key, capacity=64)
    pub = _matched_pub(a, key)
    assert small.try_recv() is None  # never blocks
    for i in range(10):
        pub.put(bytes([i]))
    assert _recv_until(big, 10) == [bytes([i]) for i in range(10)]
    # The small ring kept the newest four only (Zenoh never blocked on it).
    assert _recv_until(small, 4) == [bytes([i]) for i in range(6, 10)]
    assert small.try_recv() is None


def test_wake_returns_a_token_that_stays_in_its_session(pair):
    a, b = pair
    key = b.key("master", "pose")
    sub = b.subscribe_polled(key)
    remote = FifoMailbox(maxlen=8)
    a.subscribe(key, remote)
    _matched_pub(b, key)  # a's subscription has reached b
    threading.Timer(0.05, sub.wake).start()
    payload = sub.recv()  # blocks (GIL released) until the timer's wake
    assert sub.is_wake(payload)
    assert not sub.is_wake(b"") and not sub.is_wake(payload[:-1])
    # A real sample after the wake reaches both; the remote session never saw the token.
    _matched_pub(b, key).put(b"data")
    assert sub.recv() == b"data"
    assert remote.get(EVENT_TIMEOUT_S) == b"data"
    assert remote.drain() == []


def test_recv_ends_with_none_when_the_session_closes():
    tr = Transport(ZenohConfig(prefix=unique_prefix())).open()
    sub = tr.subscribe_polled(tr.key("slave", "pose"))
    threading.Timer(0.05, tr.close).start()
    assert sub.recv() is None
    assert sub.closed and sub.try_recv() is None
    sub.wake()  # harmless once closed


def _inbox(tr, key, counters):
    source = tr.subscribe_polled(key)
    return Inbox(TorqueCommand, counters, fifo=True, expected_sender="cell0/slave",
                 source=source)


def test_inbox_decodes_on_take_and_counts_a_remote_empty_payload(pair):
    a, b = pair
    key = b.key("slave", "hw/torque_cmd")
    counters = RejectionCounters()
    inbox = _inbox(b, key, counters)
    raw = _matched_pub(a, key)
    sender = StreamPublisher(raw, "cell0/slave")
    raw.put(b"")  # an empty payload from the network is a message, and a malformed one
    sender.put(torque_msg(sender, 7, np.arange(7.0)))
    assert inbox.wait(EVENT_TIMEOUT_S)
    item = inbox.take()
    assert item[1].tick == 7 and np.array_equal(item[1].tau, np.arange(7.0))
    assert sum(counters.snapshot().values()) == 1


def test_inbox_wait_times_out_through_the_waker_and_is_woken_by_a_late_delivery(pair):
    from services.faults.channel import build_channel
    from teleop_config.cell import load_config

    a, b = pair
    key = b.key("slave", "hw/torque_cmd")
    config = load_config(overrides={"run.clock": "realtime", "impairments": [
        {"kind": "delay", "stream": "slave/hw/torque_cmd", "delay_ms": 20.0}]})
    channel = build_channel(config, "slave/hw/torque_cmd", "slave-hw")
    inbox = Inbox(TorqueCommand, RejectionCounters(), fifo=True, expected_sender="cell0/slave",
                  channel=channel, source=b.subscribe_polled(key))
    stop = threading.Event()

    def waker():  # what ServiceRuntime's waker thread does
        while not stop.wait(0.005):
            inbox.wake_if_due(time.monotonic())

    thread = threading.Thread(target=waker, daemon=True)
    thread.start()
    try:
        t0 = time.monotonic()
        assert inbox.wait(0.05) is False
        assert time.monotonic() - t0 >= 0.05
        # A delivery the delaying fault channel holds ends a blocked wait once it is due.
        sender = StreamPublisher(_matched_pub(a, key), "cell0/slave")
        sender.put(torque_msg(sender, 3, np.zeros(7)))
        t1 = time.monotonic()
        assert inbox.wait(EVENT_TIMEOUT_S)
        assert time.monotonic() - t1 < EVENT_TIMEOUT_S / 2  # woken when due, not at timeout
        assert inbox.take()[1].tick == 3
    finally:
        stop.set()
        thread.join()
