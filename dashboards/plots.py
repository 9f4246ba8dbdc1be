"""PNG figures of a run for the report (matplotlib, headless: ``Figure`` + the Agg canvas,
no pyplot state, no display needed). Every function takes the records (and what else it
plots), writes one PNG and returns its path.

Conventions of every figure: the time axis is run time in seconds (tick × control period);
the operator script's phases are shaded behind every time plot, with their legend at the top
of the figure; each axis's own legend sits above it, never over the data; x, y, z are red,
green, blue; every axis label has its unit.
"""

from __future__ import annotations

from itertools import pairwise
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from dashboards.recorder.series import XYZ_COLOURS
from teleop_core.metrics import engaged_mask, orientation_errors
from teleop_records.records import Records

__all__ = ["plot_forces", "plot_loop_timing", "plot_lyapunov", "plot_orientation_error",
           "plot_tracking_error"]

_PHASE_COLOURS = {"free": "#dbe9f6", "approach": "#fde9c9", "hold": "#f9d3d3",
                  "release": "#dcefd9", "settle": "#eeeeee"}
_RGB = tuple(tuple(c / 255 for c in rgb) for rgb in XYZ_COLOURS)
_MASTER, _SLAVE = "#1f77b4", "#ff7f0e"
_FAULT = "#c0392b"  # a scenario's fault windows


def _figure(rows: int = 1, cols: int = 1, height_per_row: float = 2.4) -> tuple[Figure, list]:
    fig = Figure(figsize=(10.0, height_per_row * rows + 0.9), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    axes = [fig.add_subplot(rows, cols, i + 1) for i in range(rows * cols)]
    return fig, axes


def _shade_phases(axes, t: np.ndarray, phase: np.ndarray) -> None:
    """Background bands per operator phase on every axis of ``axes``; the phases' legend
    once, at the top of the figure."""
    if t.size == 0:
        return
    edges = np.concatenate([[0], np.nonzero(phase[1:] != phase[:-1])[0] + 1, [t.size]])
    for ax in axes:
        for a, b in pairwise(edges):
            ax.axvspan(t[a], t[min(b, t.size - 1)], lw=0, zorder=0,
                       color=_PHASE_COLOURS.get(str(phase[a]), "#f4f4f4"))
    names = list(dict.fromkeys(str(p) for p in phase[edges[:-1]]))
    handles = [Patch(color=_PHASE_COLOURS.get(n, "#f4f4f4"), label=n) for n in names]
    axes[0].figure.legend(handles=handles, loc="outside upper right", ncols=len(names),
                          fontsize=8, frameon=False, title="operator phase:",
                          title_fontsize=8, alignment="right")


def _shade_events(axes, events, period_s: float) -> None:
    """A scenario's timeline entries (``{"label", "start", "end"}`` in ticks; ``end`` None:
    an instant, a kill) as hatched bands with their label over the first axis."""
    for ev in events:
        start = ev["start"] * period_s
        end = None if ev.get("end") is None else ev["end"] * period_s
        for ax in axes:
            if end is None:
                ax.axvline(start, color=_FAULT, lw=1.0, ls=":", zorder=1)
            else:
                ax.axvspan(start, end, facecolor="none", edgecolor=_FAULT, hatch="//",
                           lw=0.0, alpha=0.5, zorder=1)
        axes[0].text(start, 1.0, f" {ev['label']}", transform=axes[0].get_xaxis_transform(),
                     va="bottom", ha="left", fontsize=7, color=_FAULT, clip_on=False)


def _legend(ax, ncols: int = 4) -> None:
    """The axis's legend in one row above it (never over the data)."""
    ax.legend(loc="lower left", bbox_to_anchor=(0.0, 1.0), ncols=ncols, fontsize=8,
              frameon=False, borderaxespad=0.2, handlelength=1.5)


def _time_label(ax, period_s: float) -> None:
    ax.set_xlabel(f"time (s) = tick × {period_s * 1e3:g} ms")


def _save(fig: Figure, path: Path) -> Path:
    fig.savefig(path, format="png")
    return path


def new_figure(rows: int = 1, cols: int = 1, figsize=(10.0, 4.0)) -> tuple[Figure, list]:
    """A headless figure (no pyplot state, no backend switch) and its axes, row-major: the
    figures of docs/ (delay sweep, virtual wall, clutch, delay margin) use it too."""
    fig = Figure(figsize=figsize, dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    return fig, [fig.add_subplot(rows, cols, i + 1) for i in range(rows * cols)]


def save_png(fig: Figure, path: Path) -> Path:
    """Write ``fig`` as PNG, creating the folder."""
    path.parent.mkdir(parents=True, exist_ok=True)
    return _save(fig, path)


def _time(rec: Records, period_s: float) -> np.ndarray:
    return rec.arrays["tick"] * period_s


def _engaged_only(rec: Records, values: np.ndarray) -> np.ndarray:
    """``values`` with the rows where a side is not fully engaged blanked (NaN): before
    indexing the error is meaningless and would swamp the scale."""
    out = np.array(values, dtype=float)
    out[~engaged_mask(rec.arrays)] = np.nan
    return out


def plot_tracking_error(rec: Records, period_s: float, path: Path, events=()) -> Path:
    """|x_s − x_m| (mm) and the components of Δx (mm), common frame, engaged ticks; a
    scenario's ``events`` as hatched bands."""
    t, a = _time(rec, period_s), rec.arrays
    fig, (ax0, ax1) = _figure(2)
    _shade_phases([ax0, ax1], t, rec.phase)
    _shade_events([ax0, ax1], events, period_s)
    err = _engaged_only(rec, np.linalg.norm(a["x_s"] - a["x_m"], axis=1) * 1e3)
    ax0.plot(t, err, color="k", lw=1.0, label="|x_s − x_m|, slave tool to mapped master tool")
    ax0.set_ylabel("position error (mm)")
    _legend(ax0)
    for i, name in enumerate("xyz"):
        ax1.plot(t, _engaged_only(rec, a["e_s"][:, i] * 1e3), lw=0.9, color=_RGB[i],
                 label=f"Δ{name} = {name}_s − {name}_m")
    ax1.set_ylabel("Δx (mm, common frame)")
    ax1.sharex(ax0)
    _time_label(ax1, period_s)
    _legend(ax1)
    fig.suptitle("Tracking error, both sides engaged (in contact the wall holds the slave "
                 "back: the error is the coupling's stretch)", fontsize=10)
    return _save(fig, path)


def _deg_from_deps(x):
    return np.degrees(2.0 * np.arcsin(np.clip(x, -1.0, 1.0)))


def _deps_from_deg(d):
    return np.sin(np.radians(d) / 2.0)


def plot_orientation_error(rec: Records, period_s: float, path: Path, events=()) -> Path:
    """Components of δε̂ (eq. 15) and its norm, engaged ticks; right axis: the angle
    between the tools, 2·asin|δε̂| (deg)."""
    t, a = _time(rec, period_s), rec.arrays
    fig, (ax,) = _figure(1, height_per_row=3.0)
    _shade_phases([ax], t, rec.phase)
    _shade_events([ax], events, period_s)
    for i in range(3):
        ax.plot(t, _engaged_only(rec, a["e_s"][:, 3 + i]), lw=0.9, color=_RGB[i],
                label=f"δε̂{i + 1}")
    ax.plot(t, _engaged_only(rec, orientation_errors(a["eps_m"], a["eps_s"])), color="k",
            lw=1.0, label="|δε̂|")
    _time_label(ax, period_s)
    ax.set_ylabel("δε̂ (unitless)")
    ax.secondary_yaxis("right", functions=(_deg_from_deps, _deps_from_deg)).set_ylabel(
        "angle = 2·asin|δε̂| (deg)")
    _legend(ax)
    fig.suptitle("Orientation error δε̂ (Euler parameters, eq. 15), both sides engaged",
                 fontsize=10)
    return _save(fig, path)


def plot_forces(rec: Records, period_s: float, force_scale: float, path: Path,
                events=()) -> Path:
    """Operator force |F_hand| against α·s·|F_contact| (eq. 31), and the contact force."""
    t, a = _time(rec, period_s), rec.arrays
    fig, (ax0, ax1) = _figure(2)
    _shade_phases([ax0, ax1], t, rec.phase)
    _shade_events([ax0, ax1], events, period_s)
    ax0.plot(t, np.linalg.norm(a["hand_wrench_m"][:, :3], axis=1), lw=1.0, color=_MASTER,
             label="|F_hand|, operator on the master")
    ax0.plot(t, force_scale * np.linalg.norm(a["wrench_s"][:, :3], axis=1), lw=1.0,
             ls="--", color=_SLAVE, label=f"α·s·|F_contact|, slave, scaled (α·s = "
                                          f"{force_scale:.3g})")
    ax0.set_ylabel("force (N)")
    _legend(ax0, ncols=2)
    for i, name in enumerate("xyz"):
        ax1.plot(t, a["wrench_s"][:, i], lw=0.9, color=_RGB[i], label=f"F_contact {name}")
    ax1.set_ylabel("contact force (N, slave base)")
    ax1.sharex(ax0)
    _time_label(ax1, period_s)
    _legend(ax1)
    fig.suptitle("Operator force vs slave contact force (equal after scaling in steady "
                 "contact, eq. 31)", fontsize=10)
    return _save(fig, path)


def _loop_hist(ax, values: np.ndarray, title: str, nominal_us: float | None) -> None:
    hi = float(np.percentile(values, 99.5))
    ax.hist(np.clip(values, None, hi), bins=60, color="#4c72b0", log=True)
    p50, p99 = np.percentile(values, [50, 99])
    ax.axvline(p50, color="k", lw=1.0, label=f"p50 {p50:.0f} µs")
    ax.axvline(p99, color="r", lw=1.0, ls="--", label=f"p99 {p99:.0f} µs")
    if nominal_us is not None:
        ax.axvline(nominal_us, color="#2ca02c", lw=1.2, ls=":",
                   label=f"control period {nominal_us:.0f} µs")
    ax.set_title(title, fontsize=9, loc="left")
    ax.set_ylabel("ticks (log)")
    ax.set_xlabel("µs (above p99.5 in the last bin)")
    ax.legend(loc="upper right", fontsize=7)


def plot_loop_timing(loops: dict[str, dict[str, tuple]], path: Path,
                     period_s: float | None = None, clock: str | None = None) -> Path | None:
    """Histograms of each loop's period between ticks and compute time per tick (µs), one
    row per loop; None if nothing was recorded. ``period_s`` marks the control period."""
    names = sorted(n for n, qs in loops.items() if any(len(v) for _, v in qs.values()))
    if not names:
        return None
    quantities = [q for q in ("period_us", "compute_us")
                  if any(len(loops[n].get(q, (None, ()))[1]) for n in names)]
    fig, axes = _figure(len(names), len(quantities), height_per_row=2.0)
    titles = {"period_us": "period between ticks", "compute_us": "compute per tick"}
    for r, name in enumerate(names):
        for c, q in enumerate(quantities):
            ax = axes[r * len(quantities) + c]
            values = loops[name].get(q, (None, np.zeros(0)))[1]
            if not len(values):
                ax.set_axis_off()
                continue
            nominal = period_s * 1e6 if (period_s and q == "period_us") else None
            _loop_hist(ax, values, f"{name}: {titles.get(q, q)}", nominal)
    title = "Loop timing"
    if clock:
        title += f" (clock: {clock}" + (
            "; lockstep, the period is the wall time per tick)" if clock == "sim" else ")")
    fig.suptitle(title, fontsize=10)
    return _save(fig, path)


def plot_lyapunov(ticks: np.ndarray, values: np.ndarray, period_s: float, path: Path,
                  rec: Records | None = None) -> Path:
    """L (eq. 46) over time; with ``rec``, only where both sides are engaged, phases shaded."""
    t, v = np.asarray(ticks) * period_s, np.array(values, dtype=float)
    fig, (ax,) = _figure(1, height_per_row=2.8)
    if rec is not None and rec.n:
        rows = np.clip(np.searchsorted(rec.arrays["tick"], ticks), 0, rec.n - 1)
        v[~engaged_mask(rec.arrays)[rows]] = np.nan
        _shade_phases([ax], _time(rec, period_s), rec.phase)
    ax.plot(t, v, lw=1.0, color="#8c564b", label="L = kinetic energy of both arms + coupling "
            "and elbow spring energy (hand term absent)")
    positive = v[np.isfinite(v)]
    if positive.size and np.all(positive > 0):
        ax.set_yscale("log")  # six decades below the peak: the rest is numerical noise
        ax.set_ylim(bottom=max(positive.min(), positive.max() * 1e-6) / 2)
    else:
        ax.set_yscale("symlog", linthresh=1e-6)
    _time_label(ax, period_s)
    ax.set_ylabel("L (J)")
    _legend(ax, ncols=1)
    fig.suptitle("Lyapunov function L (eq. 46), both sides engaged", fontsize=10)
    return _save(fig, path)
