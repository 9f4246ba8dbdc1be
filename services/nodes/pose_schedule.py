"""When a controller sends its pose to the peer: every ``run.pose_period_ticks`` ticks.

The split-rate coupling: both controllers run every tick against the newest peer pose
(a zero-order hold) and the poses cross the network at ``rate_hz / pose_period_ticks``.
Both sides send on the ticks that are whole multiples of the period, on the sites' shared
tick numbering (lockstep and realtime alike), so each side knows which tick the peer's
newest pose was sent at without being told. The hold adds up to ``period − 1`` ticks to the
cross-site delay ``d``: a pose used at tick k is at most ``d + period − 1`` ticks old
(the stability checks count it: :func:`services.tune.delay_check.configured_rtt_ticks`).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["PoseSchedule"]


@dataclass(frozen=True)
class PoseSchedule:
    """``period_ticks`` ≥ 1: a pose goes out at every tick ``k`` with ``k % period == 0``."""

    period_ticks: int = 1

    def __post_init__(self) -> None:
        if self.period_ticks < 1:
            raise ValueError(f"pose_period_ticks: must be ≥ 1, got {self.period_ticks}")

    @classmethod
    def of(cls, config) -> PoseSchedule:
        return cls(config.run.pose_period_ticks)

    def due(self, tick: int) -> bool:
        """A pose is sent at ``tick``."""
        return tick % self.period_ticks == 0

    def newest_sent(self, tick: int) -> int:
        """The newest tick ≤ ``tick`` at which a pose was sent."""
        return tick - tick % self.period_ticks

    @property
    def hold_ticks(self) -> int:
        """The most ticks the hold adds to a pose's age (``period − 1``)."""
        return self.period_ticks - 1
