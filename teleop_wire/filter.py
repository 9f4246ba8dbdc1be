"""Receive-side filtering of one stream: duplicates, reordering, staleness, wrong sender.

A control loop wants the *latest* message of each stream and nothing older (DESIGN "One
control tick": receivers drop stale, duplicated and out-of-order messages). One
:class:`StreamFilter` per subscribed stream keeps the newest accepted ``seq`` and
``stamp_ns`` (the *current track*) and a ring of ``replay_window`` slots holding the
``(seq, stamp_ns)`` of the last accepted message of each ``seq % replay_window``: a message
whose ``(seq, stamp_ns)`` is in the ring is a ``duplicate`` (a replayed or re-delivered copy
of one of the last ``replay_window`` seqs), anything else older is merely late
(``out_of_order``), or a candidate (below).

Continuity. A message is *continuous* with a track whose newest message has ``(seq, stamp)``
when ``seq < msg.seq <= seq + max_seq_gap`` and ``stamp <= msg.stamp_ns <= stamp +
max_stamp_gap_ns + waited``, where ``waited`` is how long the receiver's own clock advanced
since it took that newest message (``now_ns`` given to :meth:`~StreamFilter.check` both
times; 0 otherwise). A sender's stamps cannot run ahead of the time that passed: a paused or
starved sender stays continuous, a stamp forged far ahead of the last message does not
(only the clocks' rates are compared, so this holds across hosts too). Only continuous
messages are accepted at once. Ordinary loss, jitter,
the lockstep re-sends (every 50 ms, each with a fresh seq) and the site clock's announces
(every 100 ms) stay continuous; a forged stamp 1 s ahead, a seq jump of more than
``max_seq_gap`` (to 2**63) or a seq reset are not.

Confirmation. A message that is neither continuous nor a duplicate nor older than what the
filter trusts (see below) starts a *candidate* track: a restarted sender (seq 1 again), the
sender after a long outage, or a forgery. The candidate is taken over (``resyncs`` counts
the switches) by the ``confirm_messages``-th message of a row of messages each continuous
with the previous one of the candidate, with no message of the current track accepted in
between: an accepted current-track message drops the candidate, so one forged message or a
shorter burst is never accepted while the real sender is alive, and a really restarted
sender is taken over after ``confirm_messages`` messages. The messages of the candidate
before that are *held*, not accepted: the verdict that confirms the candidate releases them
(``FilterResult.released``, oldest first), so a switch loses no message (a lockstep receiver
needs every tick's); the verdict that drops a candidate reports its held messages as
``dropped`` (counted ``out_of_order``). A discontinuous message that is not continuous with
the candidate either replaces it.

Which discontinuous messages may start or extend a candidate: those with a ``stamp_ns`` at
least the current track's newest stamp minus ``max_stamp_gap_ns`` (stamps are monotonic per
sender and replays carry old stamps; the tolerance lets the live stream win back, after
``confirm_messages`` messages, from a forged message that was accepted because it looked
continuous, stamped up to ``max_stamp_gap_ns`` ahead: the live messages are then
discontinuous, stamped before it) or, once the filter has switched tracks,
newer than the newest stamp of the track it switched away from (so that the real sender
wins back a stream that a forged burst had taken over with stamps from the future). Older
messages are ``out_of_order`` (or ``duplicate``): a replay older than ``max_stamp_gap_ns``
is never accepted, a replay of a more recent capture only as a burst of at least
``confirm_messages`` messages with none of the live stream in between, and the live stream
then takes the stream back. A sender whose monotonic clock went back by more than that (a
rebooted machine) is only accepted again after ``reset()``.

A rejected message never changes the current track or the replay window (a candidate is
only remembered as a candidate). The exception is ``stale``: a continuous (or confirming)
message that is too old is still the stream's newest message, so it advances the track
before being rejected for its age, as it always did.

Staleness is measured in ticks (``max_age_ticks``: lockstep sim clock, where ticks are
shared) or in nanoseconds (``max_age_ns``: age ``now_ns - stamp_ns``, meaningful only when
sender and receiver read the same monotonic clock, i.e. the same host). Across machines
without synchronised clocks use tick ages or the echo RTT instead. Not thread-safe: use one
filter from one callback thread. The filter does no I/O: the caller logs the switches
(:attr:`StreamFilter.resyncs`, and the ``resynced`` flag of the verdict;
:func:`~teleop_wire.receive.receive` calls its ``on_resync``).
"""

from __future__ import annotations

from dataclasses import dataclass

from teleop_wire.checks import FILTER_REASONS
from teleop_wire.header import MessageBase

__all__ = [
    "ACCEPTED",
    "CONFIRM_MESSAGES",
    "MAX_SEQ_GAP",
    "MAX_STAMP_GAP_NS",
    "RESYNCED",
    "FilterResult",
    "StreamFilter",
]

#: Largest seq advance that is continuous: 0.5 s of messages at the highest rate the config
#: allows (10 kHz), i.e. loss of up to that many messages in a row.
MAX_SEQ_GAP = 5000
#: Largest stamp advance that is continuous. Must stay below 1 s (a forged
#: stamp 1 s ahead is not continuous) and well above the longest gap between two legitimate
#: consecutive messages: lockstep re-sends every 50 ms, site clock announces every 100 ms.
MAX_STAMP_GAP_NS = 500_000_000
#: Messages of a candidate track, the first included, before the filter switches to it:
#: 5 ms at 1 kHz, well inside the 20-tick watchdog.
CONFIRM_MESSAGES = 5


@dataclass(frozen=True, slots=True)
class FilterResult:
    """Verdict of :meth:`StreamFilter.check`; truthy when accepted.

    ``held``: not accepted (``out_of_order``) but kept as a candidate track's message (see
    the module docstring): not counted as a rejection unless the candidate is dropped.
    ``resynced``: this message made the filter switch to a new track (a restarted sender,
    the end of a long outage — or a forged burst of ``confirm_messages``); log it.
    ``released``: the candidate's held messages, oldest first, to deliver before this one.
    ``dropped``: held messages of a candidate this message made the filter give up (count
    them as ``out_of_order``)."""

    accepted: bool
    reason: str | None = None
    resynced: bool = False
    held: bool = False
    released: tuple[MessageBase, ...] = ()
    dropped: int = 0

    def __bool__(self) -> bool:
        return self.accepted


ACCEPTED = FilterResult(True)
RESYNCED = FilterResult(True, None, True)
_REJECT = {reason: FilterResult(False, reason) for reason in FILTER_REASONS}
_STALE_RESYNCED = FilterResult(False, "stale", True)
_HELD = FilterResult(False, "out_of_order", held=True)


class StreamFilter:
    """Accept or reject the decoded messages of one stream (see the module docstring).

    ``expected_type`` is used by :func:`~teleop_wire.receive.receive` when decoding.
    ``expected_sender``: if given, other senders are ``wrong_sender``; if not, the filter
    locks onto the sender of the first accepted message until :meth:`reset`.
    ``accept_restarts=False``: never switch tracks (discontinuous messages are rejected
    until :meth:`reset`).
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
        max_seq_gap: int = MAX_SEQ_GAP,
        max_stamp_gap_ns: int = MAX_STAMP_GAP_NS,
        confirm_messages: int = CONFIRM_MESSAGES,
    ) -> None:
        if max_age_ticks is not None and max_age_ticks < 0:
            raise ValueError(f"max_age_ticks: must be >= 0, got {max_age_ticks}")
        if max_age_ns is not None and max_age_ns < 0:
            raise ValueError(f"max_age_ns: must be >= 0, got {max_age_ns}")
        if not 1 <= replay_window <= 4096:
            raise ValueError(f"replay_window: must be 1..4096, got {replay_window}")
        if max_seq_gap < 1:
            raise ValueError(f"max_seq_gap: must be >= 1, got {max_seq_gap}")
        if max_stamp_gap_ns < 0:
            raise ValueError(f"max_stamp_gap_ns: must be >= 0, got {max_stamp_gap_ns}")
        if confirm_messages < 1:
            raise ValueError(f"confirm_messages: must be >= 1, got {confirm_messages}")
        self.expected_type = expected_type
        self.expected_sender = expected_sender
        self.max_age_ticks = max_age_ticks
        self.max_age_ns = max_age_ns
        self.replay_window = replay_window
        self.accept_restarts = accept_restarts
        self.max_seq_gap = max_seq_gap
        self.max_stamp_gap_ns = max_stamp_gap_ns
        self.confirm_messages = confirm_messages
        self.accepted = 0
        #: Switches to a candidate track (restarts, ends of long outages, forged bursts).
        self.resyncs = 0
        self.reset()

    @property
    def restarts(self) -> int:
        """Former name of :attr:`resyncs`."""
        return self.resyncs

    def reset(self) -> None:
        """Forget the stream's history (sender lock, last seq, replay window, candidate)."""
        self.sender_id: str | None = self.expected_sender
        self.last_seq = 0
        self.last_stamp_ns = -1
        #: slot seq % replay_window: (seq, stamp_ns) of an accepted message, or None
        self._ring: list[tuple[int, int] | None] = [None] * self.replay_window
        #: Stamp of the track the filter last switched away from (None: never switched).
        self._left_stamp_ns: int | None = None
        self._last_rx_ns: int | None = None  # the receiver's clock at the newest accepted
        #: (seq, stamp_ns, messages so far, the receiver's clock at its newest) or None
        self._cand: tuple[int, int, int, int | None] | None = None
        self._held: list[MessageBase] = []  # the candidate's messages, oldest first

    @property
    def candidate(self) -> tuple[int, int, int] | None:
        """The candidate track: ``(newest seq, newest stamp_ns, messages)``, or None."""
        return None if self._cand is None else self._cand[:3]

    def check(
        self, msg: MessageBase, now_tick: int | None = None, now_ns: int | None = None
    ) -> FilterResult:
        """Accept ``msg`` (and remember it) or say why not.

        ``now_tick`` is required when ``max_age_ticks`` is set, ``now_ns`` (the receiver's
        ``time.monotonic_ns()``) when ``max_age_ns`` is set; missing ones raise ``ValueError``.
        ``now_ns``, when given, also widens the continuity bound by the receiver's time since
        the track's newest message (see the module docstring); staleness by ``now_ns`` is only
        checked when ``max_age_ns`` is set.
        """
        if self.sender_id is not None and msg.sender_id != self.sender_id:
            return _REJECT["wrong_sender"]
        if self._ring[msg.seq % self.replay_window] == (msg.seq, msg.stamp_ns):
            return _REJECT["duplicate"]
        resynced, dropped = False, 0
        released: tuple[MessageBase, ...] = ()
        if self.last_stamp_ns >= 0:  # a track exists
            if self._continuous(msg, self.last_seq, self.last_stamp_ns, self._last_rx_ns,
                                now_ns):
                dropped = self._drop_candidate()
            else:
                verdict = self._discontinuous(msg, now_ns)
                if verdict is not None:
                    return verdict
                resynced, released = True, self._release()
        self._remember(msg, now_ns)
        if self._too_old(msg, now_tick, now_ns):
            if resynced:
                return _STALE_RESYNCED
            return FilterResult(False, "stale", dropped=dropped) if dropped else _REJECT["stale"]
        self.accepted += 1
        if resynced:
            released = tuple(m for m in released if not self._too_old(m, now_tick, now_ns))
            self.accepted += len(released)
            return FilterResult(True, None, True, released=released) if released \
                else RESYNCED
        return FilterResult(True, dropped=dropped) if dropped else ACCEPTED

    def _too_old(self, msg: MessageBase, now_tick: int | None, now_ns: int | None) -> bool:
        if self.max_age_ticks is not None:
            if now_tick is None:
                raise ValueError("now_tick: required by max_age_ticks")
            if now_tick - msg.tick > self.max_age_ticks:
                return True
        if self.max_age_ns is not None:
            if now_ns is None:
                raise ValueError("now_ns: required by max_age_ns")
            if now_ns - msg.stamp_ns > self.max_age_ns:
                return True
        return False

    def _drop_candidate(self) -> int:
        """Give up the candidate track; the number of its held messages."""
        dropped = len(self._held)
        self._cand, self._held = None, []
        return dropped

    def _release(self) -> tuple[MessageBase, ...]:
        """The confirmed candidate's held messages, entered in the replay ring."""
        held, self._held = self._held, []
        for m in held:
            self._ring[m.seq % self.replay_window] = (m.seq, m.stamp_ns)
        return tuple(held)

    def _continuous(self, msg: MessageBase, seq: int, stamp_ns: int, rx_ns: int | None,
                    now_ns: int | None) -> bool:
        gap = self.max_stamp_gap_ns
        if rx_ns is not None and now_ns is not None and now_ns > rx_ns:
            gap += now_ns - rx_ns  # the receiver waited that long too: a paused sender
        return 0 < msg.seq - seq <= self.max_seq_gap and 0 <= msg.stamp_ns - stamp_ns <= gap

    def _discontinuous(self, msg: MessageBase, now_ns: int | None) -> FilterResult | None:
        """A message not continuous with the current track: its rejection, or None when it
        confirms the candidate (the filter has then switched to it)."""
        seq, stamp = msg.seq, msg.stamp_ns
        eligible = stamp >= self.last_stamp_ns - self.max_stamp_gap_ns or (
            self._left_stamp_ns is not None and stamp > self._left_stamp_ns)
        if not (self.accept_restarts and eligible):
            return _REJECT["out_of_order"]
        cand = self._cand
        dropped = 0
        if cand is not None and self._continuous(msg, cand[0], cand[1], cand[3], now_ns):
            count = cand[2] + 1
        else:
            count, dropped = 1, self._drop_candidate()
        if count < self.confirm_messages:
            self._cand = (seq, stamp, count, now_ns)
            self._held.append(msg)
            return FilterResult(False, "out_of_order", held=True, dropped=dropped) \
                if dropped else _HELD
        # Confirmed: switch tracks. The ring keeps the copies it knows (exact seq and stamp).
        self.resyncs += 1
        self._left_stamp_ns = self.last_stamp_ns
        self._cand = None
        return None

    def _remember(self, msg: MessageBase, now_ns: int | None) -> None:
        """Record ``msg`` as the newest of the current track (also when it is then rejected
        as stale)."""
        self._ring[msg.seq % self.replay_window] = (msg.seq, msg.stamp_ns)
        self.last_seq = msg.seq
        self.last_stamp_ns = msg.stamp_ns
        self._last_rx_ns = now_ns
        if self.sender_id is None:
            self.sender_id = msg.sender_id
