"""The commands print what they mean, not pybullet's C-level banners (real entry point).

pybullet writes ``pybullet build time: …`` to stderr on import and ``argv[0]=`` to stdout
on every DIRECT connection, from C (sim_hw.quiet keeps both off the terminal).
"""

from __future__ import annotations

import subprocess
import sys

import pytest

BANNERS = ("pybullet build time", "argv[0]=")


def _teleop(*args: str) -> str:
    done = subprocess.run([sys.executable, "-m", "services.cli", *args], capture_output=True,
                          text=True, timeout=300)
    assert done.returncode in (0, 1), done.stderr[-2000:]
    return done.stdout + done.stderr


def test_help_prints_no_banner():
    out = _teleop("--help")
    assert "Usage" in out
    assert not [b for b in BANNERS if b in out], out[:500]


def test_flags_show_no_value_type_in_help():
    out = _teleop("demo", "--help")
    assert "--no-record" in out and "--logs" in out
    assert "<bool>" not in out, out


@pytest.mark.slow
def test_a_reference_run_prints_no_banner(tmp_path):
    """``teleop sim`` builds both sites (three pybullet connections)."""
    config = tmp_path / "short.toml"
    config.write_text("[run]\nmax_ticks = 50\n")
    out = _teleop("sim", "--config", str(config))
    assert "ticks" in out  # its summary
    assert not [b for b in BANNERS if b in out], out[:500]


def test_the_summary_gives_every_metric_its_unit_and_labels_the_transitions():
    from rich.console import Console

    from services.display import print_summary
    from teleop_records.summary import UNITS

    metrics = dict.fromkeys(UNITS, 1.0)
    loop = {"ticks": 2000, "period_p50_us": 1000.0, "period_p99_us": 1400.0,
            "compute_p50_us": 250.0, "deadline_misses": 3, "loop_cpu_s": 0.75}
    summary = {"motion": "demo", "clock": "sim", "ticks": 3, "metrics": metrics,
               "loops": {"slave": loop, "master": {**loop, "loop_cpu_s": None}},
               "rejected": {},
               "states": [{"tick": 21, "side": "master", "change": "ALIGNING->ENGAGED"}]}
    console = Console(record=True, width=200)
    print_summary(summary, console)
    out = console.export_text()
    for name, unit in UNITS.items():
        line = next(row for row in out.splitlines() if name in row)
        assert unit in line, (name, line)
    assert "CPU µs/tick" in out
    # The slave's CPU per tick: 0.75 s over 2000 ticks; the master reported none.
    cells = {row.split("│")[1].strip(): row.split("│")[-2].strip()
             for row in out.splitlines() if row.count("│") == 8}
    assert cells["slave"] == "375" and cells["master"] == "—"
    assert "safety transitions (tick: side FROM → TO): 21: master ALIGNING → ENGAGED" in out


def test_a_scenario_prints_its_figures_as_a_table_with_units():
    from rich.console import Console

    from services.scenario.figures import FIGURE_UNITS, figures_table

    figs = {"position_rms_mm": 1.23456, "max_operator_force_n": 8.0,
            "max_contact_force_n": 16.0, "engaged_fraction": 0.97, "max_age_s": 21,
            "max_age_m": 21, "first_event": {"label": "blackout", "start": 3500, "end": 4000},
            "hold_after_ticks": 21, "fade_after_ticks": 21, "reengaged_after_ticks": None,
            "rejected": {"master": {}, "slave": {"out_of_order": 3}}}
    assert set(figs) == set(FIGURE_UNITS)
    console = Console(record=True, width=200)
    console.print(figures_table(figs))
    out = console.export_text()
    for name, unit in FIGURE_UNITS.items():
        line = next(row for row in out.splitlines() if f" {name} " in row)
        assert unit in line, (name, line)
    assert "1.235" in out and "blackout 3500–4000" in out and "slave: out_of_order 3" in out
    reengaged = next(row for row in out.splitlines() if "reengaged_after_ticks" in row)
    assert "—" in reengaged
