"""Weaknesses the fault-injection layer found in the current system, pinned as strict xfails.

Each test states the behaviour a user would expect; it fails today. When the system is
fixed the test passes, pytest reports XPASS as a failure (strict), and the marker goes.
"""

from __future__ import annotations

import numpy as np
import pytest

from teleop_core.messages import (
    PeerPose,
    RejectionCounters,
    SafetyState,
    StreamFilter,
    encode,
    receive,
)


def pose(tick: int) -> bytes:
    return encode(PeerPose(
        schema_version=1, sender_id="cell0/master", seq=tick, tick=tick,
        stamp_ns=1_000_000 + 1000 * tick, position_m=np.array([0.6, 0.0, 0.45]),
        eps=np.array([0.0, 0.0, 0.0, 1.0]), linear_velocity_m_per_s=np.zeros(3),
        angular_velocity_rad_per_s=np.zeros(3), state=SafetyState.ENGAGED,
    ))


@pytest.mark.xfail(strict=True, reason="no checksum, and the filter trusts stamp_ns: one bit "
                   "flip in a stamp's high bits makes every later message 'out_of_order'")
def test_one_flipped_stamp_bit_does_not_cut_the_stream_for_good():
    f, counters = StreamFilter(expected_type=PeerPose), RejectionCounters()
    assert receive(pose(1), f, counters) is not None
    corrupted = bytearray(pose(2))
    corrupted[31] ^= 0x40  # stamp_ns (bytes 24..31): bit 62
    receive(bytes(corrupted), f, counters)
    later = [receive(pose(t), f, counters) is not None for t in range(3, 100)]
    assert sum(later) >= 90, counters
