"""Ticks a realtime loop skipped are left out of the metrics (``Records.present``).

A realtime controller that falls behind takes the newest joint state and skips the ticks in
between: their rows never arrive and their fields stay zero. The summary must not read
those zeros as a pose (the coupling potential of x = 0 raised L by ~150 J at each).
"""

from __future__ import annotations

import numpy as np
import pytest

from services.local import run_reference
from services.telemetry import SERVICE_FIELDS, RecordAssembler, TelemetryBatch
from teleop_config.cell import load_config
from teleop_records.summary import build_summary


@pytest.fixture(scope="module")
def reference():
    cfg = load_config(None, {"run.max_ticks": None}, environ={})
    return cfg, run_reference(cfg).records


def _skip_master_ticks(rec, ticks):
    out = rec.trimmed(rec.n)
    for name in SERVICE_FIELDS["master"]:
        out.arrays[name][ticks] = 0
    return out


@pytest.mark.slow
def test_skipped_ticks_are_left_out_of_every_metric(reference):
    cfg, rec = reference
    release = np.nonzero(rec.phase == "release")[0]
    skipped = release[[10, 200, 201, 900]]
    whole = build_summary(rec, cfg, {})
    holes = _skip_master_ticks(rec, skipped)
    unmarked = build_summary(holes, cfg, {})
    assert unmarked["metrics"]["lyapunov_max_increase"] > 100 * max(
        whole["metrics"]["lyapunov_max_increase"], 1e-3)  # zeros read as a pose
    holes.present[skipped] = False
    marked = build_summary(holes, cfg, {})
    assert marked["missing_ticks"] == 4 and whole["missing_ticks"] == 0
    for name, value in whole["metrics"].items():  # 4 of the ~11 500 ticks fewer
        if value is not None:
            assert marked["metrics"][name] == pytest.approx(value, rel=1e-3, abs=1e-9), name


def test_the_assembler_marks_the_ticks_a_service_never_sent():
    asm = RecordAssembler(6, 6, 7)
    for service, fields in SERVICE_FIELDS.items():
        ticks = [0, 1, 3, 4, 5] if service == "slave" else range(6)  # slave skipped tick 2
        for t in ticks:
            arrays = {f: (np.zeros(1, dtype=np.int64) if f == "phase_code"
                          else asm.records.arrays[f][t:t + 1].copy()) for f in fields}
            asm.add(TelemetryBatch(service, t, arrays))
    rec = asm.finish()
    assert rec.present.tolist() == [True, True, False, True, True, True]
