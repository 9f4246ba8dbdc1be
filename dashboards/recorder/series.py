"""Names and colours of the plotted series of a recording (static ``SeriesLines``), so that
every line in the viewer says what it is, in which frame and unit, and x/y/z are told apart.

x, y, z are red, green, blue everywhere (as the axes of the 3D views); the master's side is
blue and the slave's orange where two sides share a plot; joints use a fixed palette.
"""

from __future__ import annotations

from dashboards.recorder import paths

__all__ = ["JOINT_COLOURS", "LOOP_COLOURS", "SERIES", "XYZ_COLOURS", "loop_series"]

Colour = tuple[int, int, int]

XYZ_COLOURS: tuple[Colour, Colour, Colour] = ((214, 39, 40), (44, 160, 44), (31, 119, 180))
MASTER_COLOUR: Colour = (31, 119, 180)
SLAVE_COLOUR: Colour = (255, 127, 14)
NORM_COLOUR: Colour = (40, 40, 40)
JOINT_COLOURS: tuple[Colour, ...] = (
    (31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
    (140, 86, 75), (227, 119, 194),
)
LOOP_COLOURS: dict[str, Colour] = {
    "master": MASTER_COLOUR, "master-hw": (120, 170, 220),
    "slave": SLAVE_COLOUR, "slave-hw": (250, 190, 120),
}
_QUAT_COLOURS = (*XYZ_COLOURS, NORM_COLOUR)


def _xyz(fmt: str) -> tuple[tuple[str, Colour], ...]:
    return tuple((fmt.format(a), c) for a, c in zip("xyz", XYZ_COLOURS, strict=True))


def _joints(fmt: str, n: int) -> tuple[tuple[str, Colour], ...]:
    return tuple((fmt.format(i + 1), JOINT_COLOURS[i % len(JOINT_COLOURS)]) for i in range(n))


def _quat(side: str) -> tuple[tuple[str, Colour], ...]:
    return tuple((f"ε{i + 1} {side}", c) for i, c in enumerate(_QUAT_COLOURS))


def _passivity(side: str) -> tuple[tuple[str, Colour], ...]:
    """Columns of ``teleop_records.records.passivity_row`` (the passivity layer,
    docs/passivity.md)."""
    names = ("E_in (J)", "E_out (J)", "margin E_in,peer − E_out (J)", "damping β", "dissipated (J)")
    return tuple((f"{side} {n}", JOINT_COLOURS[i]) for i, n in enumerate(names))


#: Entity path → ((series name, RGB), ...) in column order.
SERIES: dict[str, tuple[tuple[str, Colour], ...]] = {
    "/records/e_s/dx": _xyz("Δ{} (m)"),
    "/records/e_s/deps": tuple((f"δε̂{i + 1}", c) for i, c in enumerate(XYZ_COLOURS)),
    "/records/wrench_s/force": _xyz("F_contact {} (N)"),
    "/records/wrench_s/torque": _xyz("M_contact {} (N·m)"),
    "/records/hand_wrench_m/force": _xyz("F_hand {} (N)"),
    "/records/hand_wrench_m/torque": _xyz("M_hand {} (N·m)"),
    "/records/x_m": _xyz("x_m {} (m)"),
    "/records/x_s": _xyz("x_s {} (m)"),
    "/records/target_m": _xyz("target {} (m)"),
    "/records/eps_m": _quat("master"),
    "/records/eps_s": _quat("slave"),
    "/records/q_m": _joints("q{} master (rad)", 6),
    "/records/qd_m": _joints("q̇{} master (rad/s)", 6),
    "/records/tau_m": _joints("τ{} master (N·m)", 6),
    "/records/q_s": _joints("q{} slave (rad)", 7),
    "/records/qd_s": _joints("q̇{} slave (rad/s)", 7),
    "/records/tau_s": _joints("τ{} slave (N·m)", 7),
    "/records/gain_m": (("master gain scale", MASTER_COLOUR),),
    "/records/gain_s": (("slave gain scale", SLAVE_COLOUR),),
    "/records/age_m": (("master: age of the slave pose it used (ticks)", MASTER_COLOUR),),
    "/records/age_s": (("slave: age of the master pose it used (ticks)", SLAVE_COLOUR),),
    "/records/grip": (("grip (0 = let go, 1 = held)", NORM_COLOUR),),
    "/records/passivity_m": _passivity("master"),
    "/records/passivity_s": _passivity("slave"),
    "/records/state_m": (("master safety state (code; names in /states)", MASTER_COLOUR),),
    "/records/state_s": (("slave safety state (code; names in /states)", SLAVE_COLOUR),),
    paths.POSITION_ERROR: (("|x_s − x_m| (mm)", NORM_COLOUR), *_xyz("Δ{} (mm)")),
    paths.ORIENTATION_ERROR: (("|δε̂|", NORM_COLOUR), *(
        (f"δε̂{i + 1}", c) for i, c in enumerate(XYZ_COLOURS))),
    paths.ORIENTATION_ANGLE: (("angle between the tools (deg)", NORM_COLOUR),),
    paths.FORCE_NORMS: (("|F_hand| operator on master (N)", MASTER_COLOUR),
                        ("α·s·|F_contact| slave, scaled (N)", SLAVE_COLOUR)),
    paths.LYAPUNOV: (("L (J)", (140, 86, 75)),),
    paths.GAP_TICKS: (("ticks missing", (214, 39, 40)),),
}


def loop_series(loop: str, quantity: str) -> tuple[str, Colour]:
    """Name and colour of ``/stats/loops/<loop>/<quantity>`` (``period_us``/``compute_us``)."""
    what = {"period_us": "period", "compute_us": "compute"}.get(quantity, quantity)
    colour = LOOP_COLOURS.get(loop, NORM_COLOUR)
    if what == "compute":  # darker shade of the loop's colour
        colour = tuple(int(c * 0.6) for c in colour)
    return f"{loop} {what} (µs)", colour
