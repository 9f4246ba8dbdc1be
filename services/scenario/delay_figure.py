"""The delay table and plot of docs/passivity.md: ``python -m services.scenario.delay_figure``.

Runs :func:`services.scenario.delay_sweep.sweep` over round-trip delays, without and with the
passivity layer (and the force-feedback gains), prints a markdown table and writes the plot.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from dashboards.plots import new_figure, save_png
from services.scenario.delay_sweep import DelayPoint, run_point, sweep, threshold_ms

__all__ = ["main", "markdown_table", "plot"]

RTTS_MS = (2, 10, 50, 100, 120, 140, 160, 200, 300, 500)
FEEDBACK = ((1.0, 20.0), (2.0, 20.0), (1.0, 200.0))


def markdown_table(points: list[DelayPoint]) -> str:
    base = {p.passivity: p.tracking_error_mm for p in points if p.rtt_ms == min(
        q.rtt_ms for q in points)}
    lines = [
        "| RTT (ms) | passivity | k_f | force mean (N) | force std (N) | force max (N) | "
        "max slave τ (N·m) | reflection error | drift (mm) | dissipated (J) | stable |",
        "|---:|:---:|---:|---:|---:|---:|---:|---:|---:|---:|:---:|",
    ]
    for p in points:
        drift = p.tracking_error_mm - base.get(p.passivity, p.tracking_error_mm)
        lines.append(
            f"| {p.rtt_ms:g} | {'on' if p.passivity else 'off'} | {p.force_feedback_gain:g} | "
            f"{p.force_mean_n:.2f} | {p.force_std_n:.2f} | {p.force_max_n:.1f} | "
            f"{p.slave_torque_max_nm:.1f} | {100 * p.reflection_error:.1f}% | {drift:+.2f} | "
            f"{p.dissipated_j:.3f} | {'yes' if p.stable else '**no**'} |"
        )
    return "\n".join(lines)


def plot(points: list[DelayPoint], path: Path) -> Path:
    fig, axes = new_figure(1, 3, figsize=(13, 3.8))
    for passivity, style in ((False, "o--"), (True, "s-")):
        pts = sorted((p for p in points if p.passivity == passivity
                      and p.force_feedback_gain == 0.0), key=lambda p: p.rtt_ms)
        if not pts:
            continue
        label = "passivity on" if passivity else "paper's coupling (off)"
        rtt = [p.rtt_ms for p in pts]
        axes[0].plot(rtt, [p.force_std_n for p in pts], style, label=label)
        axes[1].plot(rtt, [100 * p.reflection_error for p in pts], style, label=label)
        base = pts[0].tracking_error_mm
        axes[2].plot(rtt, [p.tracking_error_mm - base for p in pts], style, label=label)
    axes[0].axhline(1.0, color="grey", lw=0.8)
    axes[0].set(xlabel="round-trip delay (ms)", ylabel="contact force std in hold (N)",
                title="stability in contact", yscale="log")
    axes[1].set(xlabel="round-trip delay (ms)", ylabel="force-reflection error (%)",
                title="transparency: force")
    axes[2].set(xlabel="round-trip delay (ms)", ylabel="tracking error change (mm)",
                title="transparency: position drift")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    return save_png(fig, path)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", type=Path, default=Path("docs/figures/passivity_delay.png"))
    parser.add_argument("--rtts", default=",".join(map(str, RTTS_MS)))
    args = parser.parse_args(argv)
    rtts = [float(r) for r in args.rtts.split(",")]
    points = sweep(rtts, progress=lambda p: print(f"  {p.rtt_ms:g} ms, passivity "
                                                 f"{p.passivity}: std {p.force_std_n:.2f} N"))
    feedback = []
    for gain, rtt in FEEDBACK:
        for passivity in (False, True):
            feedback.append(run_point(rtt, passivity, gain))
    off = [p for p in points if not p.passivity]
    print(f"\nthreshold without the layer: stable up to {threshold_ms(off)[0]} ms, "
          f"oscillatory from {threshold_ms(off)[1]} ms RTT\n")
    print(markdown_table(points))
    print("\nforce/torque-sensor feedback (Fig. 6a):\n")
    print(markdown_table(feedback))
    print(f"\nplot: {plot(points, args.out)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
