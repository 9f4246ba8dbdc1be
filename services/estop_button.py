"""``teleop estop [--clear]``: the emergency-stop button of a running cell.

A press is put on ``<prefix>/<cell>/operator/estop`` every ``RESEND_S`` until both hardware
services report it latched on ``<side>/estop`` (their :class:`EStopState`), or the timeout.
A clear names each hardware's latch (from its report) and is re-sent until both report it
released; a hardware refuses while either arm moves (services/procs/estop.py), so a clear
goes through once both are at rest within the timeout, or fails with the refusal's reason.

Exit codes: 0 when both hardware services acknowledged; 1 otherwise, naming the one that
did not and why (no report: the cell is not running there, or that site is cut off — its
own watchdog holds it meanwhile; press again once it is back).
"""

from __future__ import annotations

import threading
import time

from services.button_priority import BUTTON_PRIORITY
from services.procs.realtime import try_realtime_priority
from services.transport import Transport
from services.wire import StreamPublisher
from teleop_wire import DecodeError, EStop, EStopState, decode

__all__ = ["CLEAR_RESEND_S", "HARDWARE", "RESEND_S", "Acknowledgements", "estop_command"]

#: The hardware services whose reports acknowledge a press or a clear.
HARDWARE = ("master-hw", "slave-hw")
#: A press is re-sent this often until acknowledged; a clear every ``CLEAR_RESEND_S``
#: (each refused one is logged by the hardware).
RESEND_S = 0.02
CLEAR_RESEND_S = 0.1


class Acknowledgements:
    """The newest report of each hardware service (a Zenoh callback feeds :meth:`add`)."""

    def __init__(self, cell: str) -> None:
        self._senders = {f"{cell}/{hw}": hw for hw in HARDWARE}
        self.reports: dict[str, EStopState] = {}
        self.changed = threading.Event()
        self.rejected = 0

    def add(self, payload: bytes) -> None:
        try:
            msg = decode(payload, EStopState)
        except DecodeError:
            self.rejected += 1
            return
        hw = self._senders.get(msg.sender_id)
        if hw is None:
            self.rejected += 1
            return
        self.reports[hw] = msg
        self.changed.set()

    def pending(self, latched: bool) -> list[str]:
        """The hardware services not (yet) reporting ``latched``."""
        return [hw for hw in HARDWARE
                if hw not in self.reports or self.reports[hw].latched != latched]


def _message(pub: StreamPublisher, press: bool, latch: str, reason: str) -> EStop:
    return EStop(**pub.header(0), press=press, latch=latch, reason=reason)


def estop_command(config, *, clear: bool, timeout_s: float, reason: str, echo=print) -> int:
    """Press (or clear) the cell's emergency stop; 0 once both hardware services say so.

    The button runs above the cell's loops (services/button_priority.py), at least at
    ``run.realtime_priority`` + 2 where allowed; Zenoh's threads, started after, inherit it.
    """
    prio = config.run.realtime_priority
    if prio is not None and prio + 2 > BUTTON_PRIORITY:
        try_realtime_priority(min(prio + 2, 99))

    acks = Acknowledgements(config.cell)
    what = "clear" if clear else "press"
    where = (f"cell {config.cell!r} under prefix {config.transport.prefix!r} via "
             f"{config.transport.connect or 'scouting'}")
    t = Transport(config.transport).open()
    try:
        for side in ("master", "slave"):
            t.subscribe(t.key(side, "estop"), acks.add)
        pub = StreamPublisher(t.publisher(t.key("operator", "estop")),
                              f"{config.cell}/estop")
        pub.wait_matched(min(timeout_s, 2.0))
        deadline = time.monotonic() + timeout_s
        while True:
            if clear:  # each latched hardware's clear names its latch
                for report in list(acks.reports.values()):
                    if report.latched:
                        pub.put(_message(pub, False, report.latch, reason))
            else:
                pub.put(_message(pub, True, "", reason))
            waiting = acks.pending(latched=not clear)
            if not waiting:
                break
            if time.monotonic() > deadline:
                return _failed(echo, what, acks, waiting, where, timeout_s)
            acks.changed.wait(CLEAR_RESEND_S if clear else RESEND_S)
            acks.changed.clear()
    finally:
        t.close(timeout_s=1.0)  # the button has done its work; a frozen peer may not answer
    for hw in HARDWARE:
        r = acks.reports[hw]
        state = f"latched (latch {r.latch})" if r.latched else "released"
        echo(f"{hw}: {state}; arm {'at rest' if r.at_rest else 'moving'} "
             f"({r.speed_rad_per_s:.3f} rad/s)")
    echo("emergency stop " + ("cleared" if clear else "pressed: both arms are held"))
    return 0


def _failed(echo, what: str, acks: Acknowledgements, waiting: list[str], where: str,
            timeout_s: float) -> int:
    for hw in waiting:
        report = acks.reports.get(hw)
        if report is None:
            echo(f"{hw}: no report within {timeout_s:g} s from {where} (is the cell running, "
                 "or is that site cut off? its own watchdog holds its arm meanwhile)")
        elif report.refused:
            echo(f"{hw}: the {what} was refused: {report.refused}")
        else:
            echo(f"{hw}: still {'latched' if report.latched else 'not latched'}")
    echo(f"emergency stop: the {what} was not acknowledged by {', '.join(waiting)}")
    return 1
