"""Receive-side filtering of one stream: duplicates, reordering, staleness, wrong sender.

A control loop wants the *latest* message of each stream and nothing older (DESIGN "One
control tick": receivers drop stale, duplicated and out-of-order messages). One
:class:`StreamFilter` per subscribed stream keeps the newest accepted ``seq`` and a bitmask
of the ``replay_window`` sequence numbers below it, so a replayed or duplicated message is
told apart from a merely late one.

Sender restarts: a restarted sender begins again at ``seq = 1``. A message whose ``seq`` is
not newer but whose ``stamp_ns`` is newer than every message accepted so far can only come
from a new incarnation (stamps are monotonic per sender and replays carry old stamps), so
it is accepted and the filter resynchronises (``restarts`` counts these). Conversely a
message with a newer ``seq`` but an older ``stamp_ns`` than the last accepted one comes from
a past incarnation (a replay) and is ``out_of_order``. A sender whose monotonic clock went
backwards (a rebooted machine) is therefore only accepted again after ``reset()``.

Staleness is measured in ticks (``max_age_ticks``: lockstep sim clock, where ticks are
shared) or in nanoseconds (``max_age_ns``: age ``now_ns - stamp_ns``, meaningful only when
sender and receiver read the same monotonic clock, i.e. the same host). Across machines
without synchronised clocks use tick ages or the echo RTT instead. Not thread-safe: use one
filter from one callback thread.
"""

from __future__ import annotations

from dataclasses import dataclass

from teleop_core.messages.errors import FILTER_REASONS
from teleop_core.messages.header import MessageBase

__all__ = ["ACCEPTED", "FilterResult", "StreamFilter"]


@dataclass(frozen=True, slots=True)
class FilterResult:
    """Verdict of :meth:`StreamFilter.check`; truthy when accepted."""

    accepted: bool
    reason: str | None = None

    def __bool__(self) -> bool:
        return self.accepted


ACCEPTED = FilterResult(True)
_REJECT = {reason: FilterResult(False, reason) for reason in (*FILTER_REASONS, "out_of_range")}


class StreamFilter:
    """Accept or reject the decoded messages of one stream (see the module docstring).

    ``expected_type`` is used by :func:`~teleop_core.messages.receive` when decoding.
    ``expected_sender``: if given, other senders are ``wrong_sender``; if not, the filter
    locks onto the sender of the first accepted message until :meth:`reset`.
    """

    def __init__(
        self,
        *,
        expected_type: type[MessageBase] | tuple[type[MessageBase], ...] | None = None,
        expected_sender: str | None = None,
        max_age_ticks: int | None = None,
        max_age_ns: int | None = None,
        replay_window: int = 64,
        accept_restarts: bool = True,
        max_stamp_jump_ns: int = 3600 * 10**9,
    ) -> None:
        if max_age_ticks is not None and max_age_ticks < 0:
            raise ValueError(f"max_age_ticks: must be >= 0, got {max_age_ticks}")
        if max_age_ns is not None and max_age_ns < 0:
            raise ValueError(f"max_age_ns: must be >= 0, got {max_age_ns}")
        if not 1 <= replay_window <= 4096:
            raise ValueError(f"replay_window: must be 1..4096, got {replay_window}")
        self.expected_type = expected_type
        self.expected_sender = expected_sender
        self.max_age_ticks = max_age_ticks
        self.max_age_ns = max_age_ns
        self.replay_window = replay_window
        self.accept_restarts = accept_restarts
        #: A stamp further than this ahead of the last accepted one is implausible (a
        #: corrupted high bit): rejected as ``out_of_range`` and never remembered, so that
        #: one bad message cannot make every later one look "older" (out_of_order).
        self.max_stamp_jump_ns = max_stamp_jump_ns
        self._window_mask = (1 << replay_window) - 1
        self.accepted = 0
        self.restarts = 0
        self.reset()

    def reset(self) -> None:
        """Forget the stream's history (sender lock, last seq, replay window)."""
        self.sender_id: str | None = self.expected_sender
        self.last_seq = 0
        self.last_stamp_ns = -1
        self._seen = 0  # bit i set: seq (last_seq - i) was accepted

    def check(
        self, msg: MessageBase, now_tick: int | None = None, now_ns: int | None = None
    ) -> FilterResult:
        """Accept ``msg`` (and remember it) or say why not.

        ``now_tick`` is required when ``max_age_ticks`` is set, ``now_ns`` (the receiver's
        ``time.monotonic_ns()``) when ``max_age_ns`` is set; missing ones raise ``ValueError``.
        """
        if self.sender_id is not None and msg.sender_id != self.sender_id:
            return _REJECT["wrong_sender"]
        if self.last_stamp_ns >= 0 and msg.stamp_ns - self.last_stamp_ns > self.max_stamp_jump_ns:
            return _REJECT["out_of_range"]
        verdict = self._check_seq(msg)
        if verdict is not None:
            return verdict
        self._remember(msg)
        if self.max_age_ticks is not None:
            if now_tick is None:
                raise ValueError("now_tick: required by max_age_ticks")
            if now_tick - msg.tick > self.max_age_ticks:
                return _REJECT["stale"]
        if self.max_age_ns is not None:
            if now_ns is None:
                raise ValueError("now_ns: required by max_age_ns")
            if now_ns - msg.stamp_ns > self.max_age_ns:
                return _REJECT["stale"]
        self.accepted += 1
        return ACCEPTED

    def _check_seq(self, msg: MessageBase) -> FilterResult | None:
        seq, last = msg.seq, self.last_seq
        if seq > last:
            if msg.stamp_ns < self.last_stamp_ns:  # newer seq, older stamp: a past incarnation
                return _REJECT["out_of_order"]
            return None
        if self.accept_restarts and msg.stamp_ns > self.last_stamp_ns:
            self.restarts += 1
            self.last_seq = 0
            self._seen = 0
            return None
        back = last - seq
        if back < self.replay_window and (self._seen >> back) & 1:
            return _REJECT["duplicate"]
        return _REJECT["out_of_order"]

    def _remember(self, msg: MessageBase) -> None:
        """Record ``msg`` as the newest seen (also when it is then rejected as stale)."""
        shift = msg.seq - self.last_seq
        if shift >= self.replay_window:
            self._seen = 1
        else:
            self._seen = ((self._seen << shift) | 1) & self._window_mask
        self.last_seq = msg.seq
        self.last_stamp_ns = msg.stamp_ns
        if self.sender_id is None:
            self.sender_id = msg.sender_id
