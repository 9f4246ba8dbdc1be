"""How the one-process loop carries a pose stream between the sites: ``link_of(config, ...)``.

Two kinds, one interface — ``push(sample)`` at a send tick, ``at(tick)`` the newest sample
visible at ``tick``:

* :class:`DelayLine`: the samples themselves, visible ``run.delay_ticks`` later (a clean
  stream; what the networked lockstep cell reproduces bit for bit).
* :class:`WireLink`: the stream as the networked lockstep cell carries it, when
  ``impairments`` name it: packed as the sender's loop packs it (:func:`services.wire.pose_bytes`),
  through the receiver's fault channel (:func:`services.faults.channel.build_channel`),
  decoded, filtered and counted by an :class:`~services.procs.inbox.Inbox` of the same kind
  and taken by a :class:`~services.procs.peer_buffer.PeerBuffer` by the same rule. In the
  networked loop a controller at tick k waits for the pose of tick ≤ k − d; here that pose
  was pushed before, so the same poses are visible at every tick, and the receiver's
  rejection counters see the same messages (a lockstep re-send is impaired like its
  original, so the networked counts do not depend on re-sends either).
"""

from __future__ import annotations

from collections import deque

from services.faults.channel import build_channel
from services.nodes.samples import PoseSample
from services.procs.inbox import Inbox
from services.procs.peer_buffer import PeerBuffer
from services.wire import StreamPublisher, pose_bytes, sample_of
from teleop_wire import PeerPose, RejectionCounters

__all__ = ["DelayLine", "WireLink", "link_of"]


class DelayLine:
    """Samples become visible ``delay`` ticks after they were produced."""

    #: The message the receiver last used (a wire link's; none here).
    used = None

    def __init__(self, delay: int) -> None:
        self.delay = delay
        self._queue: deque[PoseSample] = deque()
        self.latest: PoseSample | None = None

    def push(self, sample: PoseSample, echo=None) -> None:
        self._queue.append(sample)

    def at(self, tick: int) -> PoseSample | None:
        while self._queue and self._queue[0].tick <= tick - self.delay:
            self.latest = self._queue.popleft()
        return self.latest


class _Unsent:
    """The publisher of a :class:`WireLink`'s stream: the link hands the bytes over itself."""

    def put(self, payload: bytes) -> None:  # pragma: no cover - never called
        raise AssertionError("a wire link's stream is delivered by the link")


class WireLink:
    """``sender``'s poses through ``channel`` to the receiver, as the networked lockstep
    cell carries them (see the module docstring); ``counters`` are the receiver's."""

    def __init__(self, config, sender: str, channel, counters: RejectionCounters) -> None:
        self.delay = config.run.delay_ticks
        self._pub = StreamPublisher(_Unsent(), f"{config.cell}/{sender}")
        stream = f"{sender}/pose"
        self._inbox = Inbox(PeerPose, counters, True, f"{config.cell}/{sender}",
                            channel=channel, stream=stream)
        self._peers = PeerBuffer(self._inbox, counters, config.safety.stale_ticks + self.delay)
        #: The message the receiver used at its last tick (its own pose's echo fields).
        self.used: PeerPose | None = None

    def push(self, sample: PoseSample, echo: PeerPose | None = None) -> None:
        """Send ``sample``; ``echo``: what its sender last used of the other stream."""
        self._inbox(pose_bytes(self._pub, sample, echo))

    def at(self, tick: int) -> PoseSample | None:
        self._peers.now_tick = tick
        self._peers.pull()
        item = self._peers.at(tick - self.delay)
        self.used = None if item is None else item[1]
        return None if self.used is None else sample_of(self.used, tick=self.used.tick)


def link_of(config, sender: str, receiver: str, counters: RejectionCounters):
    """A :class:`WireLink` when ``config.impairments`` names ``<sender>/pose`` for
    ``receiver``, else a :class:`DelayLine`."""
    channel = build_channel(config, f"{sender}/pose", receiver)
    if channel is None:
        return DelayLine(config.run.delay_ticks)
    return WireLink(config, sender, channel, counters)
