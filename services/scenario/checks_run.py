"""Assertions on the run as a whole: rejection counters, record completeness, exit codes."""

from __future__ import annotations

import signal
from typing import Literal

import numpy as np
from pydantic import Field, NonNegativeInt

from services.faults.counts import DECODE_REASONS, expected_injections
from services.scenario.assert_base import AssertionResult, Base
from teleop_config.names import SERVICES

__all__ = ["ProcessesOk", "RecordsComplete", "RejectionsMatch"]


class RejectionsMatch(Base):
    """The receiver's rejection counters equal what the channel injected on ``stream``.

    ``what = "duplicate"``: the ``duplicate`` counter against the injected extra copies;
    ``"corrupt"``: the decoder's counters (undecodable, wrong_version, wrong_type,
    non_finite, out_of_range) against the corrupted messages. The injections are recomputed
    from the same pure decision functions over the ticks sent; the bound is the range
    between counting all of them and leaving out the last ``margin_ticks`` (whose messages
    may arrive after the receiver's final report). The ticks sent are those the sender
    reported (a realtime controller skips some). The counters are per service, so other
    streams of the receiver must be clean.
    """

    kind: Literal["rejections_match"] = "rejections_match"
    receiver: Literal["master-hw", "master", "slave", "slave-hw"]
    stream: str = Field(pattern=r"^(master|slave|operator|system)(/[A-Za-z0-9_\-]+)+$")
    what: Literal["duplicate", "corrupt"]
    margin_ticks: NonNegativeInt = 3

    def title(self) -> str:
        return self.name or f"{self.what} rejections at {self.receiver}"

    def evaluate(self, ctx) -> AssertionResult:
        imps, rate = ctx.config.impairments, ctx.rate_hz
        sent = np.nonzero(ctx.filled(_sender_of(self.stream)))[0]  # a realtime loop skips
        last = sent[max(sent.size - self.margin_ticks, 0):]
        early = expected_injections(imps, self.stream, self.receiver, rate, sent)
        hi = early[self.what]
        early.subtract(expected_injections(imps, self.stream, self.receiver, rate, last))
        lo = early[self.what]
        if self.what == "duplicate" and ctx.config.run.clock == "realtime":
            # Realtime delivers a held-back message and its copies after newer ones: the
            # filter counts those copies out_of_order, not duplicate.
            lo -= early["duplicate_delayed"]
        counts = ctx.run.finals.get(self.receiver, {}).get("rejected", {})
        if self.what == "duplicate":
            measured = counts.get("duplicate")
        else:
            measured = sum(counts.get(r, 0) for r in DECODE_REASONS) if counts else None
        ok = measured is not None and lo <= measured <= hi
        return self.result(ok, measured, [lo, hi])


def _sender_of(stream: str) -> str:
    """The service that publishes ``stream``: a side's hardware its joint states, its
    controller the rest (``master/pose`` → ``master``)."""
    side, _, name = stream.partition("/")
    return f"{side}-hw" if name == "hw/joint_state" else side


class RecordsComplete(Base):
    """Nothing was lost between the services and the records.

    Lockstep: every service reported every tick of the run. Realtime: a controller skips
    the ticks it could not answer in time, so "complete" means every row a service says it
    produced (its final ``loop.ticks``) arrived, and each hardware loop ran every tick from
    where it joined the sites' timeline (``loop.first_tick``: 0, or later after a restart)
    except the ticks it reports skipped (``loop.skipped_ticks``: its process was stopped);
    the value is ``{service: [rows received, rows produced]}``.
    """

    kind: Literal["records_complete"] = "records_complete"

    def evaluate(self, ctx) -> AssertionResult:
        if ctx.config.run.clock != "realtime":
            return self.result(bool(ctx.run.complete), bool(ctx.run.complete), True)
        value, ok = {}, True
        for name in SERVICES:
            loop = ctx.run.finals.get(name, {}).get("loop") or {}
            produced = loop.get("ticks")
            received = ctx.run.rows.get(name, 0)
            value[name] = [received, produced]
            ok &= produced is not None and received == produced
            if name.endswith("-hw"):
                due = ctx.n - loop.get("first_tick", 0) - loop.get("skipped_ticks", 0)
                ok &= produced == due
        return self.result(bool(ok), value, "received == produced; hardware: every tick")


class ProcessesOk(Base):
    """Every service exited 0, except one killed by the timeline (−SIGKILL) and not
    restarted."""

    kind: Literal["processes_ok"] = "processes_ok"

    def evaluate(self, ctx) -> AssertionResult:
        expected = dict.fromkeys(ctx.run.exit_codes, 0)
        for fault in ctx.scenario.process_faults:
            if fault.kind == "kill":
                expected[fault.service] = -signal.SIGKILL
        value = dict(ctx.run.exit_codes)
        return self.result(value == expected, value, expected)
