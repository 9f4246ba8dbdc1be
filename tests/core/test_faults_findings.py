"""Weaknesses the fault-injection layer found, pinned as tests (strict xfails while open).

Each test states the behaviour a user would expect; it fails today. When the system is
fixed the test passes, pytest reports XPASS as a failure (strict), and the marker goes.
"""

from __future__ import annotations

import numpy as np

from teleop_wire import (
    PeerPose,
    RejectionCounters,
    SafetyState,
    StreamFilter,
    encode,
    receive,
)


def pose(tick: int) -> bytes:
    return encode(PeerPose(
        schema_version=2, sender_id="cell0/master", seq=tick, tick=tick,
        stamp_ns=1_000_000 + 1000 * tick, position_m=np.array([0.6, 0.0, 0.45]),
        eps=np.array([0.0, 0.0, 0.0, 1.0]), linear_velocity_m_per_s=np.zeros(3),
        angular_velocity_rad_per_s=np.zeros(3), state=SafetyState.ENGAGED,
    ))


def test_one_flipped_stamp_bit_does_not_cut_the_stream_for_good():
    """Found by the fault layer: the filter trusted stamp_ns, so one bit flip in a stamp's high
    bits made every later message 'out_of_order'. An implausible stamp jump is now rejected
    (out_of_range) without being remembered."""
    f, counters = StreamFilter(expected_type=PeerPose), RejectionCounters()
    assert receive(pose(1), f, counters) is not None
    corrupted = bytearray(pose(2))
    corrupted[31] ^= 0x40  # stamp_ns (bytes 24..31): bit 62
    receive(bytes(corrupted), f, counters)
    later = [receive(pose(t), f, counters) is not None for t in range(3, 100)]
    assert sum(later) >= 90, counters
