"""``teleop bench`` (services.bench): structure of the results, never their timings."""

from __future__ import annotations

import importlib
import json
import math
import os

import pytest

from services.bench import print_table, run_all, runner
from services.bench.cli import bench_command
from services.bench.procstat import CpuSampler, thread_cpu_s
from services.bench.realtime import cpu_figures, loop_figures
from services.bench.result import entry, percentiles_us

ENTRY_KEYS = {"figures", "figure", "target", "unit", "kind", "ratio", "met", "command"}


def _check_entry(name: str, e: dict, quick: bool) -> None:
    assert ENTRY_KEYS <= set(e), name
    assert "error" not in e, e.get("error")
    assert e["figure"] in e["figures"], name
    value = e["figures"][e["figure"]]
    assert isinstance(value, float) and math.isfinite(value) and value > 0, (name, value)
    assert e["target"] > 0 and isinstance(e["unit"], str) and e["unit"]
    expected = value / e["target"] if e["kind"] == "max" else e["target"] / value
    assert e["ratio"] == pytest.approx(expected)
    assert e["met"] is (e["ratio"] <= 1.0)
    group = runner.ENTRIES[name]
    assert e["command"] == f"teleop bench{' --quick' if quick else ''} --only {group}"


@pytest.mark.slow
def test_run_all_cheap_benchmarks_structure():
    results = run_all(quick=True, only=["codec", "tick_slave"])
    assert set(results) == {"machine", "run", "benchmarks"}
    machine = results["machine"]
    assert machine["cpu_count"] == os.cpu_count()
    assert machine["python"].count(".") == 2 and machine["numpy"]
    assert results["run"]["groups"] == ["tick", "codec"]  # run order, not request order
    assert set(results["run"]["elapsed_s"]) == {"tick", "codec"}
    # An entry name selects its whole group.
    assert set(results["benchmarks"]) == {"tick_master", "tick_slave", "codec"}
    for name, e in results["benchmarks"].items():
        _check_entry(name, e, quick=True)
    tick = results["benchmarks"]["tick_slave"]["figures"]
    assert tick["replay_exact"] is True and tick["ticks"] == 2000
    assert {"node_median_us", "gravity_median_us", "fk_jacobian_p99_us"} <= set(tick)
    codec = results["benchmarks"]["codec"]["figures"]
    assert codec["worst_single_message_us"] >= codec["PeerPose_encode_decode_us"]
    json.dumps(results)  # the layout is JSON as it is


def test_resolve_groups_entries_and_unknown_names():
    assert runner.resolve(None) == list(runner.GROUPS)
    assert runner.resolve(["e2e,codec", "tick_master"]) == ["tick", "codec", "e2e"]
    with pytest.raises(ValueError, match="'nope'"):
        runner.resolve(["codec", "nope"])


def _fake_group(quick, context):
    figures = {"median_us": 40.0, "p99_us": 90.0}
    return {"fake": entry(figures, "median_us", 50.0, "µs", "x")}


def _failing_group(quick, context):
    raise RuntimeError("boom")


def test_a_failing_group_is_reported_and_the_others_still_run(monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(runner, "GROUPS", {"fake": (_fake_group, ("fake",)),
                                           "bad": (_failing_group, ("bad1", "bad2"))})
    monkeypatch.setattr(runner, "ENTRIES", {"fake": "fake", "bad1": "bad", "bad2": "bad"})
    path = tmp_path / "out.json"
    assert bench_command(quick=False, json_path=path, only=None) == 1
    data = json.loads(path.read_text())
    fake, bad = data["benchmarks"]["fake"], data["benchmarks"]["bad1"]
    assert fake["ratio"] == pytest.approx(0.8) and fake["met"] is True
    assert fake["command"] == "teleop bench --only fake"
    assert bad["met"] is False and "boom" in bad["error"] and "bad2" in data["benchmarks"]
    out = capsys.readouterr().out
    assert "fake" in out and "ERROR" in out
    assert bench_command(only=["missing"]) == 2


def test_entry_ratio_for_minimum_targets_and_bad_kind():
    e = entry({"x": 2.0}, "x", 5.0, "× real time", "cmd", kind="min")
    assert e["ratio"] == pytest.approx(2.5) and e["met"] is False
    assert entry({"x": 10.0}, "x", 5.0, "×", "cmd", kind="min")["met"] is True
    assert entry({"x": float("nan")}, "x", 5.0, "µs", "cmd")["met"] is False
    with pytest.raises(ValueError, match="kind"):
        entry({"x": 1.0}, "x", 1.0, "µs", "cmd", kind="avg")


def test_percentiles_and_loop_figures():
    stats = percentiles_us([1000, 2000, 3000])
    assert stats["median_us"] == 2.0 and stats["max_us"] == 3.0 and stats["n"] == 3
    assert percentiles_us([])["n"] == 0
    finals = {"master": {"loop": {"ticks": 2000, "deadline_misses": 10, "cpu_s": 1.0,
                                  "period_p50_us": 1000.0, "period_error_p99_us": 300.0}},
              "slave-hw": {"rejected": {}}}
    rows = loop_figures(finals)
    assert set(rows) == {"master"}
    assert rows["master"]["deadline_misses_pct"] == pytest.approx(0.5)
    assert rows["master"]["cpu_cores_over_run"] == pytest.approx(0.5)


def test_cell_cpu_figures_sum_the_services_and_convert_to_us_per_tick():
    finals = {name: {"loop": {"loop_wall_s": 2.0, "loop_cpu_s": 0.5 * (i + 1)}}
              for i, name in enumerate(("master-hw", "master", "slave", "slave-hw"))}
    finals["slave"]["loop"]["stage_cpu_us"] = {"p50": {"wait": 90.5, "node": 110.0},
                                               "mean": {"wait": 95.0, "node": 120.0}}
    sample = {"wall_s": 2.0, "cores": {"master": {"total": 0.25, "main": 0.2, "app-*": 0.05}}}
    flat = cpu_figures(sample, finals, rate_hz=1000.0)
    assert flat["realtime_cell_cpu_cores"] == pytest.approx(0.25 + 0.5 + 0.75 + 1.0)
    assert flat["master.cpu_us_per_tick"] == pytest.approx(500.0)
    assert flat["master.sampled_main_cores"] == pytest.approx(0.2)
    assert flat["master_site_cores"] == pytest.approx(0.5 + 0.25)
    assert flat["slave.stage.wait_p50_us"] == 90.5 and flat["slave.stage.node_p50_us"] == 110.0
    assert not any(k.startswith("master.stage.") for k in flat)
    assert flat["rt_budget_per_cpu"] is None or 0.0 < flat["rt_budget_per_cpu"] <= 1.0
    # A service that did not report makes the figure NaN (never a made-up zero).
    del finals["slave"]["loop"]
    assert math.isnan(cpu_figures({}, finals)["realtime_cell_cpu_cores"])


def test_print_table_lists_every_benchmark(capsys):
    results = {"machine": {"cpu_count": 2}, "benchmarks": {
        "a": entry({"v": 1.0}, "v", 2.0, "µs", "teleop bench --only a"),
        "b": entry({"v": 1.0}, "v", 2.0, "×", "teleop bench --only b", kind="min")}}
    print_table(results)
    out = capsys.readouterr().out
    rows = [line for line in out.splitlines()
            if line.startswith(("a ", "b ")) and ("≤" in line or "≥" in line)]
    assert len(rows) == 2 and rows[0].endswith("yes") and rows[1].endswith("NO")
    assert "≥ 2.0 ×" in rows[1] and "a  (teleop bench --only a)" in out


def test_procstat_reports_this_process_main_thread():
    threads = thread_cpu_s(os.getpid())
    assert "main" in threads and threads["main"] >= 0
    sampler = CpuSampler({"me": os.getpid()})
    sampler.start()
    sum(i * i for i in range(200_000))
    sampler.stop()
    cores = sampler.cores()["me"]
    assert cores["total"] >= 0 and sampler.wall_s > 0


@pytest.mark.parametrize("group", sorted(runner.GROUPS))
def test_every_group_is_a_module_of_the_one_door(group):
    """Each ``--only`` group is a module of services.bench with its ``bench`` function (the
    codec and zenoh ones keep ``run`` for other tools)."""
    fn, names = runner.GROUPS[group]
    module = importlib.import_module(fn.__module__)
    assert module.__name__.startswith("services.bench.") and module.bench is fn
    assert names and all(runner.ENTRIES[n] == group for n in names)
    if group in ("codec", "zenoh"):
        assert callable(module.run)


def test_repeat_prints_medians_and_writes_every_run(monkeypatch, tmp_path, capsys):
    values = iter([40.0, 60.0, 50.0])

    def varying_group(quick, context):
        return {"fake": entry({"median_us": next(values), "ok": True}, "median_us", 55.0,
                              "µs", "x")}

    monkeypatch.setattr(runner, "GROUPS", {"fake": (varying_group, ("fake",))})
    monkeypatch.setattr(runner, "ENTRIES", {"fake": "fake"})
    path = tmp_path / "out.json"
    assert bench_command(json_path=path, repeat=3) == 0
    data = json.loads(path.read_text())
    assert len(data["runs"]) == 3
    stats = data["summary"]["fake"]
    assert stats["median_us"] == {"median": 50.0, "min": 40.0, "max": 60.0}
    assert "ok" not in stats  # booleans are not averaged
    assert stats["_met"]["runs_met"] == 2
    assert "met in 2/3 runs" in capsys.readouterr().out
    assert bench_command(repeat=0) == 2
