"""What a failed run says about itself (services.diagnose): the loop that fell behind, by how
much, and where to look — from the finals, rows and transitions a run already has."""

from __future__ import annotations

from services.diagnose import explain

N = 11500


def _finals(**loops):
    base = {"ticks": N, "deadline_misses": 3, "period_p99_us": 1100.0}
    return {name: {"loop": {**base, **loops.get(name.replace("-", "_"), {})}}
            for name in ("master-hw", "master", "slave", "slave-hw")}


def test_a_healthy_run_has_nothing_to_say():
    rows = dict.fromkeys(("master-hw", "master", "slave", "slave-hw"), N)
    assert explain(_finals(), rows, N, "realtime", transitions=4) == []


def test_the_loop_that_fell_behind_is_named_worst_first_with_where_to_look():
    finals = _finals(master={"deadline_misses": 460, "period_p99_us": 2400.0},
                     slave_hw={"deadline_misses": 115, "skipped_ticks": 7})
    rows = dict.fromkeys(("master-hw", "master", "slave", "slave-hw"), N)
    lines = explain(finals, rows, N, "realtime", transitions=150)
    assert lines[0] == ("master fell behind: 460 of 11500 periods late (4.0 %), "
                        "p99 period 2.40 ms")
    assert lines[1].startswith("slave-hw fell behind: 115 of 11500 periods late (1.0 %)")
    assert "7 ticks skipped" in lines[1]
    assert "150 safety transitions" in lines
    looks = [line for line in lines if line.startswith("where to look")]
    assert len(looks) == 2 and "realtime_priority" in looks[0] and "Safety" in looks[1]


def test_missing_reports_and_lost_telemetry_are_named():
    finals = _finals()
    del finals["slave"]
    rows = {"master-hw": N, "master": N - 15, "slave": 15, "slave-hw": N}
    lines = explain(finals, rows, N, "realtime")
    assert "slave: no final report (15 of 11500 ticks arrived)" in lines
    assert "master: 15 of its 11500 ticks' telemetry never arrived" in lines
    assert any("ended early" in line for line in lines)


def test_lockstep_names_a_loop_that_stopped_short():
    finals = _finals(slave_hw={"ticks": 4000, "deadline_misses": None})
    rows = {"master-hw": N, "master": N, "slave": N, "slave-hw": 4000}
    assert explain(finals, rows, N, "sim")[0] == "slave-hw: ran 4000 of 11500 ticks"
