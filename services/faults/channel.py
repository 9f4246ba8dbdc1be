"""``build_channel(config, stream, receiver)``: the impairment channel of one receiver.

The channel sits in the receiving service between Zenoh and the decoder (the ``channel``
hook of :class:`services.procs.inbox.Inbox`): ``channel(payload, deliver)`` reads the
message's tick from its header (bytes 16..24, docs/protocol.md §3), asks the
:class:`~services.faults.plan.StreamPlan` what happens to it and calls
``deliver(payload, extra_ticks)`` zero or more times. It never blocks.

Lockstep (``clock = "sim"``): delays are ``extra_ticks`` (the pose becomes visible that many
ticks later). A lost pose is delivered as a *tombstone* — the intact bytes with
``extra_ticks = LOST`` (never visible) — so that the receiver, which waits for the peer pose
of tick k − d while the peer is in step, knows the pose of that tick will not come and does
not stall until ``run.lockstep_timeout_s`` (without it, a loss in both directions at the
same tick, or a burst longer than d + 1 ticks, deadlocks the two loops for that timeout).
A corrupted pose is delivered corrupted (the decoder rejects and counts it) and then as a
tombstone. Each tick is impaired once: the lockstep loops re-send their last message while
they wait (a fresh seq, the same tick), and a re-sent copy of an impaired tick is delivered
plainly (or as a tombstone if the tick was lost or corrupted), so the receivers' rejection
counters equal the injections. Streams other than ``*/pose`` get no tombstones and no
delays in lockstep (their loops ignore ``extra_ticks``).

Realtime: delayed copies are held until due and handed over by the receiving loop itself
(``release``, at its next look at the inbox; a blocked wait is ended by the runtime's waker
thread when one falls due); a stall's backlog is held the same way and falls due at one
instant, when the message of the interval's end arrives; a lost
message is simply not delivered; a reordered (held back) one arrives after newer ones and
is counted ``out_of_order`` by the receiver's filter.
"""

from __future__ import annotations

import heapq
import itertools
import struct
import threading
import time

from services.faults.plan import StreamPlan
from services.faults.process import ProcessFault, trigger_for
from services.faults.rng import uniform

__all__ = ["LOST", "build_channel", "corrupt_payload", "framing_bits", "header_tick"]

#: ``extra_ticks`` of a tombstone: far beyond any run, so the pose is never visible.
LOST = 1 << 40

_HEADER_BYTES = (0, 1, 2, 3, 5, 6, 7)
#: Reserved body bytes per message type (docs/protocol.md §4): always checked to be zero.
_RESERVED_BODY = {1: range(66, 72), 2: range(66, 72), 3: range(82, 88)}


def header_tick(payload: bytes) -> int:
    """The tick of a protocol message, or −1 if ``payload`` is not one."""
    if len(payload) < 24 or payload[:2] != b"TL":
        return -1
    return struct.unpack_from("<q", payload, 16)[0]


def framing_bits(payload: bytes) -> list[int]:
    """Bit indices that the decoder always validates: any flip among them is rejected."""
    body = _RESERVED_BODY.get(payload[3], ()) if len(payload) > 3 else ()
    return [8 * b + i for b in (*_HEADER_BYTES, *body) if b < len(payload) for i in range(8)]


def corrupt_payload(payload: bytes, key: int, tick: int, bits: int, positions: str) -> bytes:
    """``payload`` with ``bits`` distinct bits flipped, chosen by draws of (key, tick)."""
    candidates = framing_bits(payload) if positions == "framing" else range(8 * len(payload))
    pool = list(candidates)
    out = bytearray(payload)
    for i in range(min(bits, len(pool))):  # partial Fisher-Yates: distinct positions
        j = i + int(uniform(key, tick, 2 + i) * (len(pool) - i))
        pool[i], pool[j] = pool[j], pool[i]
        out[pool[i] // 8] ^= 1 << (pool[i] % 8)
    return bytes(out)


def _untouched(channel, payload: bytes, deliver) -> int | None:
    """The common start of both channels: fire the process-fault trigger, and deliver at
    once what no impairment concerns (returns None then); else the message's tick."""
    tick = header_tick(payload)
    if channel.trigger is not None:
        channel.trigger.check(tick)
    if tick < 0 or not channel.plan:
        deliver(payload, 0)
        return None
    return tick


class _SimChannel:
    def __init__(self, plan: StreamPlan, tombstones: bool, trigger=None) -> None:
        self.plan, self.tombstones, self.trigger = plan, tombstones, trigger
        self._seen: set[int] = set()
        self._lock = threading.Lock()

    def __call__(self, payload: bytes, deliver) -> None:
        tick = _untouched(self, payload, deliver)
        if tick is None:
            return
        with self._lock:
            first = tick not in self._seen
            self._seen.add(tick)
            d = self.plan.decide(tick, len(payload))
            stage = self.plan.corrupt_stage(tick) if d.corrupt and first else None
        pose = self.tombstones
        if d.lost is not None or d.corrupt:
            if stage is not None:
                imp = stage.imp
                deliver(corrupt_payload(payload, stage.key, tick, imp.bits, imp.positions),
                        d.extra_ticks(self.plan.rate_hz) if pose else 0)
            if pose:
                deliver(payload, LOST)
            return
        extra = d.extra_ticks(self.plan.rate_hz) if pose else 0
        deliver(payload, extra)
        if first:
            for _ in range(d.copies):
                deliver(payload, extra)


class _RealtimeChannel:
    """Delayed copies wait here until the receiving loop's next look at its inbox after
    they fall due (:meth:`release`, from ``Inbox.pump``): no thread of its own, so a
    delivery never waits for the GIL or the CPU behind the loop that will use it."""

    def __init__(self, plan: StreamPlan, trigger=None) -> None:
        self.plan, self.trigger = plan, trigger
        self._held: list = []  # heap of (due monotonic s, order, payload)
        self._order = itertools.count()
        self._lock = threading.Lock()
        self._t0 = time.monotonic()

    def _send(self, delay_s: float, deliver, payload: bytes) -> None:
        if delay_s <= 0.0:
            deliver(payload, 0)
            return
        # Due times to the nanosecond: a stall's backlog (arrival + (end − t) periods) then
        # falls due at one instant and leaves in arrival order (FIFO on ties).
        due = round(time.monotonic() + delay_s, 9)
        heapq.heappush(self._held, (due, next(self._order), payload))

    @property
    def next_due(self) -> float | None:
        """When the next held message falls due (monotonic s), or None."""
        with self._lock:
            return self._held[0][0] if self._held else None

    def release(self, deliver, now: float | None = None) -> None:
        """Deliver every held message due by ``now`` (default: the monotonic clock's now),
        in due order (FIFO on ties)."""
        now = time.monotonic() if now is None else now
        due = []
        with self._lock:
            while self._held and self._held[0][0] <= now:
                due.append(heapq.heappop(self._held)[2])
        for payload in due:
            deliver(payload, 0)

    def __call__(self, payload: bytes, deliver) -> None:
        tick = _untouched(self, payload, deliver)
        if tick is None:
            return
        with self._lock:
            d = self.plan.decide(tick, len(payload), time.monotonic() - self._t0)
            stage = self.plan.corrupt_stage(tick) if d.corrupt else None
            delay_s = d.delay_ms / 1000.0
            if d.lost is not None:
                return
            if stage is not None:
                imp = stage.imp
                payload = corrupt_payload(payload, stage.key, tick, imp.bits, imp.positions)
            for _ in range(1 + d.copies):
                self._send(delay_s, deliver, payload)


def build_channel(config, stream: str, receiver: str):
    """The channel of ``stream`` (``"master/pose"``) at ``receiver`` (``"slave"``), or
    ``None`` when no impairment or process fault of ``config.impairments`` applies."""
    rate, clock = config.run.rate_hz, config.run.clock
    entries = list(getattr(config, "impairments", None) or [])
    streamed = [e for e in entries if not isinstance(e, ProcessFault)
                and e.applies_to(stream, receiver)]
    trigger = trigger_for(entries, stream, receiver, rate)
    if not streamed and trigger is None:
        return None
    plan = StreamPlan(streamed, stream, rate, clock)
    if clock == "realtime":
        return _RealtimeChannel(plan, trigger)
    return _SimChannel(plan, tombstones=stream.endswith("/pose"), trigger=trigger)
