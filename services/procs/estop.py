"""The emergency stop, as each hardware service holds it (docs/estop.md).

The hardware acts on the stop itself, so that a dead, frozen or misbehaving controller
cannot hold it off: while latched it applies its own safe command (the slave brakes, the
master's motors go to zero torque) whatever torque commands arrive, and it sets
``JointStateFlags.ESTOP`` in its joint states, which puts its controller's safety machine
in ESTOP (re-engagement afterwards goes through ALIGNING/HOLD: no jump).

- A **press** latches at once: any well-formed :class:`~teleop_wire.EStop` with
  ``press`` on ``operator/estop`` (the ACL decides who may publish there), or the
  timeline's ``estop`` entry at its tick. Pressing again changes nothing.
- A **clear** must name the current latch (its random id, reported in
  :class:`~teleop_wire.EStopState`): a replayed or stale clear does nothing. It is
  accepted only when both arms are at rest — this one's largest |q̇| below
  ``run.estop_rest_speed_rad_per_s``, and the other site's too (lockstep: its joint state
  of the previous tick; realtime: its latest report, at most ``PEER_REPORT_MAX_AGE_S``
  old). Otherwise it is refused, logged, and the reason reported: the operator clears
  again once the arms are still.

:class:`EStopLatch` is the rule (no I/O); :class:`HardwareEStop` its inputs and report.
"""

from __future__ import annotations

import logging
import os
import time

import numpy as np

from teleop_config.faults.estop_entry import EStopEntry
from teleop_wire import DecodeError, EStop, EStopState, decode

__all__ = ["PEER_REPORT_MAX_AGE_S", "REPORT_EVERY_TICKS", "EStopLatch", "HardwareEStop"]

log = logging.getLogger(__name__)

#: A report goes out at every change and at least this often (ticks) ...
REPORT_EVERY_TICKS = 100
#: ... and this often in time (s): the receiver's filter takes stamps more than 0.5 s apart
#: as a new track (``StreamFilter``, counted ``out_of_order`` until confirmed), which 100
#: ticks of a lockstep run slower than 200 ticks/s were (a loaded 2-core machine).
REPORT_EVERY_S = 0.2
#: Realtime: the other site's report is trusted for "at rest" this long after it arrived.
PEER_REPORT_MAX_AGE_S = 0.5


class EStopLatch:
    """Latched or not, and why (see the module docstring); ``intervals`` lists the ticks
    ``[press, clear)`` it was latched (``clear`` None while it still is)."""

    def __init__(self, rest_speed_rad_per_s: float, new_id=lambda: os.urandom(8).hex()):
        self.rest_speed = rest_speed_rad_per_s
        self._new_id = new_id
        self.latched = False
        self.latch = ""
        self.refused = ""
        self.intervals: list[list] = []
        self.refusals = 0

    def at_rest(self, speed_rad_per_s: float | None) -> bool:
        return speed_rad_per_s is not None and speed_rad_per_s < self.rest_speed

    def press(self, tick: int) -> bool:
        """Latch (True if it was not latched)."""
        if self.latched:
            return False
        self.latched, self.latch, self.refused = True, self._new_id(), ""
        self.intervals.append([tick, None])
        return True

    def clear(self, tick: int, latch: str, speed: float, peer_at_rest: bool | None) -> bool:
        """Release the latch named ``latch`` if both arms are at rest; False (and
        :attr:`refused` says why) otherwise."""
        if not self.latched:
            return False
        why = ""
        if latch != self.latch:
            why = f"the clear names latch {latch or 'none'!r}, this stop is {self.latch!r}"
        elif not self.at_rest(speed):
            why = (f"this arm is moving ({speed:.3f} rad/s, rest is below "
                   f"{self.rest_speed:g} rad/s)")
        elif peer_at_rest is None:
            why = "the other site's arm is not known to be at rest (no fresh report)"
        elif not peer_at_rest:
            why = "the other site's arm is moving"
        if why:
            self.refused = why
            self.refusals += 1
            return False
        self.latched, self.latch, self.refused = False, "", ""
        self.intervals[-1][1] = tick
        return True


class HardwareEStop:
    """One hardware service's stop: the button, the timeline, the peer's report, its own.

    Call :meth:`tick` once per loop tick (before applying a command) and :meth:`poll` while
    a lockstep loop waits; ``latched`` then says whether to ignore the commands."""

    def __init__(self, rt, timeline, speed_of_peer) -> None:
        cfg = rt.config
        self.rt = rt
        self.latch = EStopLatch(cfg.run.estop_rest_speed_rad_per_s)
        self._button = rt.transport.subscribe_polled(rt.transport.key("operator", "estop"))
        other = "slave" if rt.side == "master" else "master"
        self._peer = rt.inbox(other, "estop", EStopState, fifo=False, sender=f"{other}-hw")
        self._report = rt.publisher(rt.side, "estop")
        #: Lockstep: ``speed_of_peer(tick)`` is the other arm's largest |q̇| at ``tick``
        #: (None if unknown); realtime: None, the other site's report is used.
        self._speed_of_peer = speed_of_peer
        rate = cfg.run.rate_hz
        self._script = sorted(
            (tick, press) for e in timeline if isinstance(e, EStopEntry)
            for tick, press in _ticks(e, rate))
        self._qd = None  # this tick's joint velocities; their largest |q̇| only when asked for
        self._tick = 0
        self._reported = -REPORT_EVERY_TICKS
        self._reported_at = time.monotonic()
        self._peer_report = None  # (rx_monotonic_s, EStopState)
        self._logged_refusal = ""

    @property
    def latched(self) -> bool:
        return self.latch.latched

    @property
    def _speed(self) -> float:
        """This tick's largest |q̇| (rad/s): needed by a clear and a report, not every tick."""
        qd = self._qd
        return float(np.max(np.abs(qd))) if qd is not None and len(qd) else 0.0

    def tick(self, tick: int, qd) -> bool:
        """This tick's inputs (``qd``: the arm's velocities now); True while latched."""
        self._tick, self._qd = tick, qd
        while self._script and self._script[0][0] <= tick:
            _, press = self._script.pop(0)
            if press:
                self._press("the timeline's estop entry")
            else:
                self._clear(self.latch.latch, "the timeline's estop entry")
        self.poll()
        return self.latch.latched

    def poll(self) -> None:
        """Act on what arrived on ``operator/estop``, and report if due."""
        payload = self._button.try_recv()
        while payload is not None:
            if not self._button.is_wake(payload):
                self._take(payload)
            payload = self._button.try_recv()
        if self.latch.latched and self._speed_of_peer is None:
            self._take_peer_report()  # kept current while it may be needed
        if self._tick - self._reported >= REPORT_EVERY_TICKS \
                or time.monotonic() - self._reported_at >= REPORT_EVERY_S:
            self._send()

    def _take(self, payload: bytes) -> None:
        try:
            msg = decode(payload, EStop)
        except DecodeError as exc:
            self.rt.counters.add(exc.reason)
            log.warning("%s: an undecodable e-stop message (%s) was dropped", self.rt.name,
                        exc.reason)
            return
        origin = f"{msg.sender_id} ({msg.reason or 'no reason given'})"
        if msg.press:
            self._press(origin)
        else:
            self._clear(msg.latch, origin)

    def _press(self, origin: str) -> None:
        if self.latch.press(self._tick):
            log.warning("%s: EMERGENCY STOP at tick %d, pressed by %s: the arm is held, "
                        "commands are ignored until the stop is cleared", self.rt.name,
                        self._tick, origin)
        self._send()

    def _clear(self, latch: str, origin: str) -> None:
        if not self.latch.latched:
            return
        if self.latch.clear(self._tick, latch, self._speed, self._peer_at_rest()):
            log.warning("%s: emergency stop cleared at tick %d by %s", self.rt.name,
                        self._tick, origin)
        elif self.latch.refused != self._logged_refusal:  # a repeated clear logs once
            log.warning("%s: clear by %s refused: %s", self.rt.name, origin,
                        self.latch.refused)
        self._logged_refusal = self.latch.refused
        self._send()

    def _peer_at_rest(self) -> bool | None:
        if self._speed_of_peer is not None:
            return self.latch.at_rest(self._speed_of_peer(self._tick - 1))
        self._take_peer_report()
        if self._peer_report is None:
            return None
        rx, report = self._peer_report
        return report.at_rest if time.monotonic() - rx <= PEER_REPORT_MAX_AGE_S else None

    def _take_peer_report(self) -> None:
        item = self._peer.take()
        if item is not None:
            self._peer_report = (time.monotonic(), item[1])

    def _send(self) -> None:
        pub, latch, speed = self._report, self.latch, self._speed
        msg = EStopState(**pub.header(max(self._tick, 0)), latched=latch.latched,
                         latch=latch.latch, at_rest=latch.at_rest(speed),
                         speed_rad_per_s=min(speed, 1000.0), refused=latch.refused)
        pub.put(msg)
        self._reported, self._reported_at = self._tick, time.monotonic()

    def finals(self) -> dict:
        """What the service reports at its end: the latched intervals and refusals."""
        return {"latched_ticks": [list(i) for i in self.latch.intervals],
                "refused_clears": self.latch.refusals}

    def close(self) -> None:
        self._button.undeclare()


def _ticks(entry: EStopEntry, rate_hz: float):
    start, end = entry.interval(rate_hz)
    yield start, True
    if end is not None:
        yield end, False
