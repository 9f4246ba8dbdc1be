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


def test_a_late_run_says_what_each_site_used_of_its_cpu_against_the_realtime_budget():
    timing = {"loop_wall_s": 10.0}
    finals = _finals(master={"deadline_misses": 460, **timing, "loop_cpu_s": 4.5},
                     master_hw={**timing, "loop_cpu_s": 3.5},
                     slave={**timing, "loop_cpu_s": 4.0}, slave_hw={**timing, "loop_cpu_s": 3.0})
    rows = dict.fromkeys(("master-hw", "master", "slave", "slave-hw"), N)
    lines = explain(finals, rows, N, "realtime", rt_budget_share=0.95)
    assert "master site: its loops used 0.80 of a CPU (the kernel stops FIFO loops beyond " \
           "0.95 of a CPU a period: RT throttling)" in lines
    assert any(line.startswith("slave site: its loops used 0.70 of a CPU") for line in lines)
    # Unlimited or unknown budget: the load alone; a site that did not report: no line.
    del finals["slave"]["loop"]["loop_cpu_s"]
    lines = explain(finals, rows, N, "realtime", rt_budget_share=1.0)
    assert "master site: its loops used 0.80 of a CPU" in lines
    assert not any(line.startswith("slave site") for line in lines)
    # Nothing late: no site lines.
    assert explain(_finals(), rows, N, "realtime", rt_budget_share=0.95) == []


def test_the_realtime_budget_is_read_from_the_first_readable_pair(tmp_path):
    from services.procs.realtime import rt_budget

    (tmp_path / "r").write_text("950000\n")
    (tmp_path / "p").write_text("1000000\n")
    (tmp_path / "off").write_text("-1\n")
    missing = (str(tmp_path / "none"), str(tmp_path / "p"))
    assert rt_budget((missing, (str(tmp_path / "r"), str(tmp_path / "p")))) == 0.95
    assert rt_budget(((str(tmp_path / "off"), str(tmp_path / "p")),)) == 1.0
    assert rt_budget((missing,)) is None
