"""Figures of docs/virtual_walls.md and docs/mapping.md from in-process lockstep runs.

``python -m services.scenario.feature_figures`` runs the ``virtual_wall`` library
scenario's configuration and the ``clutch`` motion, and writes
docs/figures/virtual_wall.png and docs/figures/clutch.png.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from dashboards.plots import new_figure, save_png
from services.local import run_reference
from services.scenario import load_scenario
from teleop_config.cell import load_config
from teleop_core.safety.states import SafetyState

__all__ = ["clutch_figure", "main", "virtual_wall_figure"]


def virtual_wall_figure(path: Path) -> Path:
    sc = load_scenario("virtual_wall")
    cfg = load_config(None, {"run.motion": sc.motion, **sc.config})
    rec = run_reference(cfg).records
    a, zones = rec.arrays, cfg.control.zones.zone_set("master")
    t = np.arange(rec.n) / cfg.run.rate_hz
    d_s = np.array([zones.distance(p)[0] for p in a["x_s"]]) * 1000
    d_m = np.array([zones.distance(p)[0] for p in a["x_m"]]) * 1000
    hand = np.linalg.norm(a["hand_wrench_m"][:, :3], axis=1)
    fig, (ax0, ax1) = new_figure(1, 2, figsize=(12, 3.8))
    ax0.plot(t, d_m, label="master (mapped) tool")
    ax0.plot(t, d_s, label="slave tool")
    ax0.axhline(zones.margin_m * 1000, color="grey", ls="--", lw=0.8, label="margin")
    ax0.axhline(0.0, color="red", lw=0.8, label="zone boundary")
    ax0.set(xlabel="time (s)", ylabel="distance to the zone (mm)", title="virtual wall",
            ylim=(-10, 60))
    pen = np.maximum(0.0, zones.margin_m * 1000 - d_m)
    inside = pen > 0
    ax1.plot(pen[inside], hand[inside], ".", ms=2)
    ax1.set(xlabel="master penetration into the band (mm)",
            ylabel="operator's hand force (N)", title="what the operator feels")
    for ax in (ax0, ax1):
        ax.grid(alpha=0.3)
    ax0.legend(fontsize=8)
    return save_png(fig, path)


def clutch_figure(path: Path) -> Path:
    cfg = load_config(None, {"run.motion": "clutch"})
    rec = run_reference(cfg).records
    a = rec.arrays
    t = np.arange(rec.n) / cfg.run.rate_hz
    fig, (ax,) = new_figure(figsize=(9, 3.8))
    ax.plot(t, (a["x_s"][:, 1] - a["x_s"][0, 1]) * 1000, label="slave tool y")
    ax.plot(t, (a["x_m"][:, 1] - a["x_m"][5, 1]) * 1000, "--",
            label="master tool y (mapped with the mapping in use)")
    ax.plot(t, (a["target_m"][:, 1] - a["target_m"][0, 1]) * 1000 * cfg.mapping.scale, ":",
            label="operator's hand target (× scale)")
    clutched = a["state_m"] == int(SafetyState.CLUTCH)
    ax.fill_between(t, -20, 140, where=clutched, color="orange", alpha=0.2,
                    label="master in CLUTCH (slave holds)")
    ax.set(xlabel="time (s)", ylabel="displacement (mm)", ylim=(-20, 140),
           title="clutch: re-position the master, re-index, no jump")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    return save_png(fig, path)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", type=Path, default=Path("docs/figures"))
    args = parser.parse_args(argv)
    print(virtual_wall_figure(args.out / "virtual_wall.png"))
    print(clutch_figure(args.out / "clutch.png"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
