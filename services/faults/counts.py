"""What the channels injected, recomputed outside the services from the same decisions.

A channel runs inside the receiving service, whose only report is its rejection counters
(``run.finals[service]["rejected"]``). Decisions are pure functions of (seed, stream,
tick), so the runner recomputes the injections over the ticks that were sent and compares.
"""

from __future__ import annotations

from collections import Counter

from services.faults.plan import StreamPlan
from services.faults.process import ProcessFault

__all__ = ["DECODE_REASONS", "expected_injections"]

#: Rejection reasons a corrupted message can produce (docs/protocol.md §7).
DECODE_REASONS = ("undecodable", "wrong_version", "wrong_type", "non_finite", "out_of_range")


def expected_injections(impairments, stream: str, receiver: str, rate_hz: float, ticks,
                        size: int = 252) -> Counter:
    """Counts over ``ticks`` of messages of ``stream`` at ``receiver``: ``lost`` (also per
    kind as ``lost:<kind>``), ``corrupt``, ``duplicate`` (extra copies), ``delayed`` and
    ``duplicate_delayed`` (the extra copies of delayed messages)."""
    applying = [e for e in impairments
                if not isinstance(e, ProcessFault) and e.applies_to(stream, receiver)]
    plan = StreamPlan(applying, stream, rate_hz, "sim")
    out: Counter = Counter()
    if not plan:
        return out
    for tick in ticks:
        d = plan.decide(int(tick), size)
        if d.lost is not None:
            out["lost"] += 1
            out[f"lost:{d.lost}"] += 1
        elif d.corrupt:
            out["corrupt"] += 1
        else:
            delayed = d.extra_ticks(rate_hz) > 0
            out["duplicate"] += d.copies
            out["delayed"] += int(delayed)
            out["duplicate_delayed"] += d.copies if delayed else 0
    return out
