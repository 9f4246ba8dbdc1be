"""The safety machine's transitions as they were before hysteresis and kept mappings (commit
a37811b, ``teleop_core/safety/state_machine.py``), transcribed for the regression test of
the cascade (tests/core/test_safety_machine.py). Only what the cascade needs: no clutch, no
ESTOP, no gain. Not used by the project.
"""

from __future__ import annotations

from teleop_core.safety.states import SafetyState as S


class LegacyMachine:
    """``update(age, peer_state, error_m, error_eps)`` → the transition name or None."""

    def __init__(self, side: str, config) -> None:
        self.side, self.config = side, config
        self.state, self._since, self._confirmed = S.INIT, 0, False
        self.index = False

    def _go(self, state) -> None:
        if state != self.state:
            self.state, self._since = state, 0

    def update(self, age, peer_state, error_m: float = 0.0, error_eps: float = 0.0,
               **_ignored):
        cfg = self.config
        fresh = age is not None and age <= cfg.stale_ticks
        previous, self.index = self.state, False
        if self.side == "master":
            s = self.state
            if s in (S.INIT, S.FADE) and fresh:
                self._go(S.ALIGNING)
            elif s == S.ALIGNING:
                if not fresh:
                    self._go(S.FADE)
                else:
                    self._go(S.ENGAGED)
                    self._confirmed, self.index = False, True
            elif s == S.ENGAGED:
                if peer_state == S.ENGAGED:
                    self._confirmed = True
                dropped = self._confirmed and peer_state != S.ENGAGED
                unconfirmed = not self._confirmed and self._since > cfg.confirm_ticks
                if not fresh or dropped or unconfirmed:
                    self._go(S.FADE)
        else:
            engaged_peer = fresh and peer_state == S.ENGAGED
            if self.state == S.ENGAGED:
                if not engaged_peer:
                    self._go(S.HOLD)
            elif engaged_peer and error_m <= cfg.engage_tolerance_m \
                    and error_eps <= cfg.engage_tolerance_eps:
                self._go(S.ENGAGED)
        self._since += 1
        return None if self.state == previous else f"{previous.name}->{self.state.name}"
