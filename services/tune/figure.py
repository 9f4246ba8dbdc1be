"""docs/figures/delay_margin.png: the spectral radius of the linear lockstep model versus
the round-trip delay, for the default cell (``python -m services.tune.figure``).

One curve per case of :mod:`services.tune.delay_check` (free space along x, y, z, the wall
along x, and the orientation-free sensitivity case along x), the margins marked, and the
instability onsets measured in the pybullet simulation (docs/tuning.md) for comparison.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from dashboards.plots import new_figure, save_png
from services.tune.blas import single_blas_thread
from services.tune.delay_check import axis_loop
from services.tune.plant import AXES, arm_models, axis_plant
from teleop_config.cell import load_config
from teleop_core.stability.delay import spectral_radius
from teleop_core.stability.delay_margin import delay_margin

__all__ = ["CASES", "curves", "main", "plot"]

DEFAULT_PATH = Path(__file__).resolve().parents[2] / "docs" / "figures" / "delay_margin.png"
#: (label, axis, wall, orientation free)
CASES = (("free x", "x", False, False), ("free y", "y", False, False),
         ("free z", "z", False, False), ("wall x", "x", True, False),
         ("free x, rot. free", "x", False, True))
#: Onsets measured in the simulation (docs/tuning.md): (label, last stable, first unstable).
MEASURED = (("sim free space", 106.0, 114.0), ("sim wall contact", 140.0, 150.0))


def rtt_grid(max_rtt_ms: float) -> np.ndarray:
    """Every 5 ms up to 300 ms, every 25 ms beyond (1 kHz ticks)."""
    fine = np.arange(0.0, min(300.0, max_rtt_ms) + 1e-9, 5.0)
    coarse = np.arange(325.0, max_rtt_ms + 1e-9, 25.0)
    return np.concatenate([fine, coarse])


def curves(config=None, max_rtt_ms: float = 1000.0) -> dict:
    """``{label: (rtt_ms, rho, margin_ms)}`` for every case."""
    config = config or load_config(None, environ={})
    master, slave = arm_models(config)
    plants = {a: axis_plant(config, master, slave, a) for a in AXES}
    out = {}
    with single_blas_thread():
        for label, axis, wall, free_rot in CASES:
            loop = axis_loop(plants[axis], wall, free_rot)
            rtts = rtt_grid(max_rtt_ms)
            ticks = [loop.ticks(r) for r in rtts]
            rho = np.array([spectral_radius(loop, d) for d in ticks])
            margin = delay_margin(loop, max_rtt_ms, ()).rtt_ms
            out[label] = (rtts, rho, margin)
    return out


def plot(data: dict, path: Path = DEFAULT_PATH) -> Path:
    fig, (ax,) = new_figure(figsize=(9, 4.8))
    for label, (rtts, rho, margin) in data.items():
        (line,) = ax.plot(rtts, rho - 1.0, label=label if margin is None
                          else f"{label} (margin {margin:g} ms)")
        if margin is not None:
            ax.axvline(margin, color=line.get_color(), lw=0.8, ls=":")
    for (label, lo, hi), color in zip(MEASURED, ("0.45", "0.7"), strict=True):
        ax.axvspan(lo, hi, color=color, alpha=0.35, label=f"{label}: onset {lo:g}-{hi:g} ms")
    ax.axhline(0.0, color="black", lw=0.8)
    ax.set_yscale("symlog", linthresh=1e-4)
    ax.set(xlabel="round-trip delay (ms)", ylabel="spectral radius ρ − 1 (per 1 ms tick)",
           title="linear lockstep model of the default cell: ρ > 1 is unstable")
    ax.legend(fontsize=8, loc="lower right")
    return save_png(fig, path)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=DEFAULT_PATH)
    parser.add_argument("--max-rtt-ms", type=float, default=1000.0)
    args = parser.parse_args(argv)
    data = curves(max_rtt_ms=args.max_rtt_ms)
    for label, (_, _, margin) in data.items():
        print(f"{label}: margin {margin} ms")
    print(plot(data, args.out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
