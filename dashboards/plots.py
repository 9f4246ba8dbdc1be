"""PNG figures of a run for the report (matplotlib, headless: ``Figure`` + the Agg canvas,
no pyplot state, no display needed). Every function takes the records (and what else it
plots), writes one PNG and returns its path; time axes are sim time (tick × period).
"""

from __future__ import annotations

from itertools import pairwise
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from services.records import Records
from teleop_core.metrics import engaged_mask, orientation_errors

__all__ = ["plot_forces", "plot_loop_timing", "plot_lyapunov", "plot_orientation_error",
           "plot_tracking_error"]

_PHASE_COLOURS = {"free": "#dbe9f6", "approach": "#fde9c9", "hold": "#f9d3d3",
                  "release": "#dcefd9", "settle": "#eeeeee"}


def _figure(rows: int = 1) -> tuple[Figure, list]:
    fig = Figure(figsize=(9.0, 2.6 * rows + 0.6), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    axes = [fig.add_subplot(rows, 1, i + 1) for i in range(rows)]
    return fig, axes


def _shade_phases(ax, t: np.ndarray, phase: np.ndarray) -> None:
    """Background bands per operator phase, labelled once in the legend."""
    if t.size == 0:
        return
    edges = np.concatenate([[0], np.nonzero(phase[1:] != phase[:-1])[0] + 1, [t.size]])
    seen = set()
    for a, b in pairwise(edges):
        name = str(phase[a])
        label = None if name in seen else f"phase: {name}"
        seen.add(name)
        ax.axvspan(t[a], t[b - 1], color=_PHASE_COLOURS.get(name, "#f4f4f4"), lw=0,
                   label=label, zorder=0)


def _save(fig: Figure, path: Path) -> Path:
    fig.savefig(path, format="png")
    return path


def _time(rec: Records, period_s: float) -> np.ndarray:
    return rec.arrays["tick"] * period_s


def _engaged_only(rec: Records, values: np.ndarray) -> np.ndarray:
    """``values`` with the rows where a side is not fully engaged blanked (NaN): before
    indexing the error is meaningless and would swamp the scale."""
    out = np.array(values, dtype=float)
    out[~engaged_mask(rec.arrays)] = np.nan
    return out


def plot_tracking_error(rec: Records, period_s: float, path: Path) -> Path:
    """|x_s − x_m| (mm) and the components of Δx (mm), common frame, engaged ticks."""
    t, a = _time(rec, period_s), rec.arrays
    fig, (ax0, ax1) = _figure(2)
    _shade_phases(ax0, t, rec.phase)
    err = _engaged_only(rec, np.linalg.norm(a["x_s"] - a["x_m"], axis=1) * 1e3)
    ax0.plot(t, err, color="k", lw=1.0, label="|x_s − x_m| (both sides engaged)")
    ax0.set_ylabel("position error (mm)")
    ax0.legend(loc="upper right", fontsize=8)
    for i, name in enumerate("xyz"):
        ax1.plot(t, _engaged_only(rec, a["e_s"][:, i] * 1e3), lw=0.9, label=f"Δ{name}")
    ax1.set_ylabel("Δx (mm)")
    ax1.set_xlabel("sim time (s)")
    ax1.legend(loc="upper right", fontsize=8, ncols=3)
    fig.suptitle("Tracking error (slave − master, common frame)")
    return _save(fig, path)


def plot_orientation_error(rec: Records, period_s: float, path: Path) -> Path:
    """Components of δε̂ (eq. 15) and its norm, engaged ticks."""
    t, a = _time(rec, period_s), rec.arrays
    fig, (ax,) = _figure(1)
    _shade_phases(ax, t, rec.phase)
    for i in range(3):
        ax.plot(t, _engaged_only(rec, a["e_s"][:, 3 + i]), lw=0.9, label=f"δε̂{i + 1}")
    ax.plot(t, _engaged_only(rec, orientation_errors(a["eps_m"], a["eps_s"])), color="k",
            lw=1.0, label="|δε̂|")
    ax.set_xlabel("sim time (s)")
    ax.set_ylabel("δε̂")
    ax.legend(loc="upper right", fontsize=8, ncols=4)
    fig.suptitle("Orientation error δε̂ (Euler parameters, eq. 15)")
    return _save(fig, path)


def plot_forces(rec: Records, period_s: float, force_scale: float, path: Path) -> Path:
    """Operator force |F_hand| against α·s·|F_contact| (eq. 31), and the contact force."""
    t, a = _time(rec, period_s), rec.arrays
    fig, (ax0, ax1) = _figure(2)
    _shade_phases(ax0, t, rec.phase)
    ax0.plot(t, np.linalg.norm(a["hand_wrench_m"][:, :3], axis=1), lw=1.0,
             label="|F_hand| (operator on master)")
    ax0.plot(t, force_scale * np.linalg.norm(a["wrench_s"][:, :3], axis=1), lw=1.0,
             ls="--", label=f"α·s·|F_contact| (α·s = {force_scale:.3g})")
    ax0.set_ylabel("force (N)")
    ax0.legend(loc="upper right", fontsize=8)
    for i, name in enumerate("xyz"):
        ax1.plot(t, a["wrench_s"][:, i], lw=0.9, label=f"F_contact {name}")
    ax1.set_ylabel("contact force (N, slave base)")
    ax1.set_xlabel("sim time (s)")
    ax1.legend(loc="upper right", fontsize=8, ncols=3)
    fig.suptitle("Operator force vs slave contact force")
    return _save(fig, path)


def plot_loop_timing(loops: dict[str, dict[str, tuple]], path: Path) -> Path | None:
    """Histograms of each loop's compute time and period (µs); None if nothing recorded."""
    series = [(f"{name} {q.removesuffix('_us')}", v) for name, qs in sorted(loops.items())
              for q, (_, v) in sorted(qs.items()) if len(v)]
    if not series:
        return None
    fig, axes = _figure(len(series))
    for ax, (label, values) in zip(axes, series, strict=True):
        hi = float(np.percentile(values, 99.5))
        ax.hist(np.clip(values, None, hi), bins=80, color="#4c72b0", log=True)
        p50, p99 = np.percentile(values, [50, 99])
        ax.axvline(p50, color="k", lw=1.0, label=f"p50 {p50:.1f} µs")
        ax.axvline(p99, color="r", lw=1.0, ls="--", label=f"p99 {p99:.1f} µs")
        ax.set_ylabel(label)
        ax.legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("µs (clipped at p99.5)")
    fig.suptitle("Loop timing")
    return _save(fig, path)


def plot_lyapunov(ticks: np.ndarray, values: np.ndarray, period_s: float, path: Path) -> Path:
    """L (eq. 46) over time."""
    fig, (ax,) = _figure(1)
    ax.plot(ticks * period_s, values, lw=1.0, color="#8c564b")
    ax.set_yscale("symlog", linthresh=1e-6)
    ax.set_xlabel("sim time (s)")
    ax.set_ylabel("L (J)")
    fig.suptitle("Lyapunov value L (eq. 46)")
    return _save(fig, path)
