"""The per-side safety state machine: watchdog, hold/fade, aligned (re-)engagement, ESTOP.

Ticks are the only clock, so the machine is deterministic in lockstep and identical in the
one-process reference and in the networked services. The application watchdog decides
staleness from the peer pose's age in ticks (never Zenoh's 10 s lease): *fresh* is an age
≤ ``stale_ticks``; *recovered* is fresh for ``recover_ticks`` consecutive ticks, counted from
the start or from the last FADE or HOLD (hysteresis: a burst of late poses costs one HOLD
and one FADE, never an ENGAGED ⇄ FADE cascade). Every engagement waits for it, the first
one too, so that both sides count the same ticks: a master that (re-)indexes then finds the
slave ready to engage within a tick or two, before the operator has moved it on.

Master::

    INIT ─recovered─▶ ALIGNING ─(auto_engage or engage request)─▶ ENGAGED (ramp up)
    ENGAGED ─slave stale, or slave left ENGAGED─▶ FADE (gain → 0 over fade_ticks)
    FADE ─recovered, mapping kept─▶ ENGAGED   (resume: the gain goes on from where it is)
    FADE ─recovered, otherwise─▶ ALIGNING     (re-index the mapping onto the slave, then engage)
    ENGAGED ─clutch pressed─▶ CLUTCH (gain → 0 over fade_ticks; the slave holds)
    CLUTCH ─clutch released─▶ ALIGNING       (re-index: the slave never jumps)
    CLUTCH ─slave stale─▶ FADE
    ESTOP ─cleared, recovered─▶ ALIGNING

The mapping is *kept* when the FADE came from an ENGAGED the slave had confirmed and the
master moved at most ``reindex_tolerance_m``/``_eps`` since it left ENGAGED (``moved_*``,
measured by the node). Then the coupling comes back on the old mapping from the gain it had
faded to, at 1/``ramp_ticks`` per tick — already while the slave's poses are fresh again
and the machine waits for ``recover_ticks`` — so that a short outage in contact restores
the push without the operator pushing further. Otherwise the master re-indexes and ramps
from 0, as after a clutch.

Slave::

    INIT ─recovered, master pose in ENGAGED, aligned─▶ ENGAGED (ramp up)
    ENGAGED ─master stale or master not ENGAGED─▶ HOLD (hold position with joint damping)
    HOLD ─recovered, master pose in ENGAGED, aligned─▶ ENGAGED (ramp up)
    ESTOP ─cleared─▶ HOLD  (always: recovery counts from the HOLD, as after any outage)

*Aligned*: the coupling error e = [Δx; δε̂] (eqs. 15, 36b) is within ``engage_tolerance_m``/
``_eps`` of zero (a master that re-indexed onto this slave) or of the error the contact
held in equilibrium when the slave entered HOLD (``held_error_*``, measured by the node from
its last engaged wrench, eq. 31, :mod:`teleop_core.safety.equilibrium`): a master that kept
its mapping and did not move brings that error back; pushing 16 N on the wall it is 8 mm,
in free space zero (a tracking lag at the HOLD is not a push to bring back).

ESTOP is entered from any state on request and latched until :meth:`clear_estop`; a
cleared master leaves it for ALIGNING once recovered (a re-index), a cleared slave for HOLD
on the next tick, even when the master's stop cleared first and it is ENGAGED again.
The master re-indexes its workspace mapping onto the slave's pose whenever it leaves
ALIGNING (the ``index`` flag), so that the slave never jumps at (re-)engagement, and goes on
re-indexing every tick until the slave confirms that engagement: until then its coupling
has nothing to reflect (the held slave does not follow it), and the slave, whenever it
hears the master again — after a one-way burst of lost poses too — finds it mapped onto its
own pose (``burst_loss``: every re-engagement within 0.16 mm, where the single index left
up to 3.9 mm of the operator's motion and pulled the hand toward the held slave).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from teleop_core.safety.config import SafetyConfig
from teleop_core.safety.states import SafetyState

__all__ = ["SafetyConfig", "SafetyDecision", "SafetyMachine"]


@dataclass(frozen=True)
class SafetyDecision:
    """What the controller must do this tick."""

    state: SafetyState
    gain_scale: float
    index: bool = False
    transition: str | None = None


class SafetyMachine:
    """One side's machine; ``side`` is ``"master"`` or ``"slave"``. Call :meth:`update` once a
    tick with the peer's age (``None`` if never heard), its state and this tick's error."""

    def __init__(self, side: str, config: SafetyConfig | None = None) -> None:
        if side not in ("master", "slave"):
            raise ValueError(f"side: must be 'master' or 'slave', got {side!r}")
        self.side = side
        self.config = config or SafetyConfig()
        self.state = SafetyState.INIT
        self._scale = 0.0
        self._ramp_from, self._ramp_n = 0.0, 0
        self._since = 0
        self._fresh_run = 0
        self._confirmed, self._resumed = False, False
        self._kept = False  # master: this FADE may resume on the mapping the slave engaged on
        self._seg_kind: str | None  # set on the next line
        self._seg_gain, self._seg_kind, self._seg_n = 0.0, None, 0  # FADE: the gain's piece
        self._estop = False

    def request_estop(self) -> None:
        self._estop = True

    def clear_estop(self) -> None:
        self._estop = False

    def update(
        self,
        peer_age_ticks: int | None,
        peer_state: SafetyState | None,
        error_m: float = 0.0,
        error_eps: float = 0.0,
        engage_request: bool = False,
        clutch: bool = False,
        moved_m: float = math.inf,
        moved_eps: float = math.inf,
        held_error_m: float = math.inf,
        held_error_eps: float = math.inf,
    ) -> SafetyDecision:
        """One tick. ``clutch`` (master only): the operator holds the clutch button.
        ``moved_*`` (master): how far its mapped pose moved since the slave may last have
        heard it (unknown: re-index). ``held_error_*`` (slave): |e − e_eq|, e_eq the error
        its contact held when it left ENGAGED (unknown: only |e| counts)."""
        fresh = peer_age_ticks is not None and peer_age_ticks <= self.config.stale_ticks
        self._fresh_run = min(self._fresh_run + 1, self.config.recover_ticks) if fresh else 0
        recovered = self._fresh_run >= self.config.recover_ticks
        cfg = self.config
        if self.state == SafetyState.FADE and not (moved_m <= cfg.reindex_tolerance_m
                                                   and moved_eps <= cfg.reindex_tolerance_eps):
            self._kept = False  # moved beyond the tolerance: this FADE ends in a re-index
        previous = self.state
        index = False
        if self._estop:
            self._go(SafetyState.ESTOP)
        elif self.side == "master":
            index = self._master(fresh, recovered, peer_state, engage_request, clutch)
        else:
            self._slave(fresh, recovered, peer_state, (error_m, error_eps),
                        (held_error_m, held_error_eps))
        self._since += 1
        self._scale = self._gain(fresh)
        moved = None if self.state == previous else f"{previous.name}->{self.state.name}"
        return SafetyDecision(self.state, self._scale, index, moved)

    def _go(self, state: SafetyState) -> None:
        if state != self.state:
            if state in (SafetyState.FADE, SafetyState.CLUTCH):
                # The slave last engaged on this mapping (or we resumed on one it had).
                self._kept = self.state == SafetyState.ENGAGED and (self._confirmed
                                                                    or self._resumed)
                self._seg_kind = None  # a new piece from the gain it has
            if state in (SafetyState.FADE, SafetyState.HOLD):
                self._fresh_run = 0  # recovery counts from here: the outage shows first
            self.state, self._since = state, 0

    def _engage(self, ramp_from: float, resumed: bool = False) -> None:
        self._go(SafetyState.ENGAGED)
        self._ramp_from, self._resumed, self._ramp_n = ramp_from, resumed, 0
        self._confirmed = False

    def _master(self, fresh: bool, recovered: bool, peer_state: SafetyState | None,
                engage_request: bool,
                clutch: bool) -> bool:
        s, cfg = self.state, self.config
        may_engage = not clutch and (cfg.auto_engage or engage_request)
        if s in (SafetyState.INIT, SafetyState.ESTOP) and recovered:
            self._go(SafetyState.ALIGNING)
        elif s == SafetyState.FADE and recovered:
            if self._kept and may_engage:
                self._engage(self._scale, resumed=True)  # the old mapping, the gain goes on
            elif self._scale == 0.0:
                self._go(SafetyState.ALIGNING)
        elif s == SafetyState.CLUTCH:
            if not fresh:
                self._go(SafetyState.FADE)
            elif not clutch:
                self._go(SafetyState.ALIGNING)
        elif s == SafetyState.ALIGNING:
            if not fresh:
                self._go(SafetyState.FADE)
            elif may_engage:
                self._engage(0.0)
                return True
        elif s == SafetyState.ENGAGED:
            if peer_state == SafetyState.ENGAGED:
                self._confirmed = True
            dropped = self._confirmed and peer_state != SafetyState.ENGAGED
            # A resumed master's slave is due within a watchdog and a recovery: one that
            # does not hear it (a one-way outage) must not hold the hand at the old push.
            wait = cfg.stale_ticks + cfg.recover_ticks if self._resumed else cfg.confirm_ticks
            unconfirmed = not self._confirmed and self._since > wait
            if not fresh or dropped or unconfirmed:
                self._go(SafetyState.FADE)
                self._kept = self._kept and not unconfirmed  # a slave that never came back
            elif clutch:
                self._go(SafetyState.CLUTCH)
            else:  # indexed, not confirmed yet: follow the held slave (see the docstring)
                return not self._confirmed and not self._resumed
        return False

    def _slave(self, fresh: bool, recovered: bool, peer_state: SafetyState | None,
               error: tuple[float, float], held_error: tuple[float, float]) -> None:
        engaged_peer = fresh and peer_state == SafetyState.ENGAGED
        if self.state == SafetyState.ENGAGED:
            if not engaged_peer:
                self._go(SafetyState.HOLD)
        elif self.state == SafetyState.ESTOP:  # cleared: held first, whatever the master does
            self._go(SafetyState.HOLD)
        elif engaged_peer and recovered:
            if self._within(*error) or self._within(*held_error):
                self._engage(0.0)

    def _within(self, m: float, eps: float) -> bool:
        cfg = self.config
        return m <= cfg.engage_tolerance_m and eps <= cfg.engage_tolerance_eps

    def _gain(self, fresh: bool) -> float:
        """The coupling's gain scale this tick, continuous across every transition.

        ENGAGED: ``min(1, g0 + n/ramp_ticks)`` n ticks after engaging, g0 = 0 after an index,
        the gain of the last FADE tick after a resume; an indexed master counts n from the
        slave's confirmation, so that both ramps run together (when the master's led, the
        partly held slave dragged the operator's hand, 5.0 N at the end of ``burst_loss``).
        FADE and CLUTCH are piecewise, each piece starting from the gain g0 it takes over,
        n ticks into it:

        * while the mapping may be kept, down ``g0 (1 − (n/fade_ticks)²)``: a fade that
          starts slowly and keeps most of the force through a short outage (84 % after 40
          ticks at the default 100), and in FADE back up ``min(1, g0 +
          n/ramp_ticks)`` on ticks with a fresh slave pose;
        * once it cannot (the master moved beyond the tolerance, the slave never confirmed,
          a clutch), out ``g0 (1 − n/recover_ticks)``: the coupling is off by the time the
          link has recovered, and the re-index, which waits for a zero gain, is not delayed.
        """
        cfg = self.config
        if self.state == SafetyState.ENGAGED:
            if self.side == "slave" or self._confirmed or self._resumed:
                self._ramp_n += 1  # an indexed master waits for the slave to ramp with it
            return min(1.0, self._ramp_from + self._ramp_n / cfg.ramp_ticks)
        if self.state not in (SafetyState.FADE, SafetyState.CLUTCH):
            return 0.0
        kind = "out"
        if self._kept:
            kind = "up" if fresh and self.state == SafetyState.FADE else "down"
        if kind != self._seg_kind:
            self._seg_gain, self._seg_kind, self._seg_n = self._scale, kind, 0
        self._seg_n += 1
        if kind == "up":
            return min(1.0, self._seg_gain + self._seg_n / cfg.ramp_ticks)
        if kind == "down":
            u = self._seg_n / cfg.fade_ticks
            return max(0.0, self._seg_gain * (1.0 - u * u))
        return max(0.0, self._seg_gain * (1.0 - self._seg_n / cfg.recover_ticks))
