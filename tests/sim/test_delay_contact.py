"""Contact with the stiff wall under round-trip delay (in-process lockstep, real physics).

Brackets the stability threshold of the paper's coupling that docs/passivity.md reports
(the table comes from ``python -m services.scenario.delay_figure``), shows that the passivity
layer keeps the same contact steady beyond it, and reproduces the instability of the
force/torque-sensor feedback at a high gain with phase lag. The library scenarios
contact_delay_{10,100,200,500}ms run the same contact through the real processes.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from services.scenario.delay_sweep import run_point, threshold_ms

pytestmark = pytest.mark.timeout(300)

DOC = Path(__file__).resolve().parents[2] / "docs" / "passivity.md"


def _documented_threshold() -> tuple[float, float]:
    m = re.search(r"stable up to (\d+) ms,\s+oscillatory\s+from (\d+) ms", DOC.read_text())
    assert m, "docs/passivity.md states the threshold"
    return float(m.group(1)), float(m.group(2))


@pytest.mark.slow
def test_the_documented_delay_threshold_of_the_paper_coupling_holds():
    below, above = _documented_threshold()
    points = [run_point(below, passivity=False), run_point(above, passivity=False)]
    assert threshold_ms(points) == (below, above)
    assert points[1].force_std_n > 2.0, "clearly oscillatory above the threshold"


@pytest.mark.slow
def test_the_passivity_layer_keeps_contact_steady_beyond_the_threshold():
    _, above = _documented_threshold()
    p = run_point(above, passivity=True)
    assert p.stable and p.dissipated_j > 0.0, "stable, and the controller did act"
    assert abs(p.force_mean_n - 16.1) < 1.0, "the same steady contact force as without delay"


@pytest.mark.slow
def test_force_feedback_at_high_gain_with_lag_is_unstable_and_the_layer_fixes_it():
    off = run_point(20.0, passivity=False, force_feedback_gain=1.0)
    on = run_point(20.0, passivity=True, force_feedback_gain=1.0)
    assert not off.stable and on.stable
    assert on.reflection_error < 0.05


def test_the_table_and_the_plot_of_a_sweep(tmp_path):
    """delay_figure's table marks unstable points and reports the drift against the
    smallest delay; the plot is written (values here are made up: formatting only)."""
    from services.scenario.delay_figure import markdown_table, plot
    from services.scenario.delay_sweep import DelayPoint

    def point(rtt, passivity, std, tracking):
        return DelayPoint(rtt, passivity, 0.0, 16.0, std, 20.0, 40.0, 0.01, tracking, 0.0)

    points = [point(10, False, 0.05, 8.0), point(200, False, 5.0, 9.5),
              point(10, True, 0.05, 8.0), point(200, True, 0.06, 8.2)]
    rows = markdown_table(points).splitlines()[2:]
    assert rows[1].endswith("| **no** |") and "| +1.50 |" in rows[1]
    assert rows[3].endswith("| yes |") and "| +0.20 |" in rows[3]
    out = plot(points, tmp_path / "sub" / "delay.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
