"""The gain-selection report of a configured cell: all checks, their numbers, and its text.

:func:`build_report` runs the checks of :mod:`services.tune.checks` and
:mod:`services.tune.delay_check` and returns a JSON-ready dict; :func:`render_report`
prints it with rich.
"""

from __future__ import annotations

from rich.console import Console
from rich.table import Table

from services.tune.blas import single_blas_thread
from services.tune.checks import limit_cycles, sigma_workspace, stability_relation
from services.tune.delay_check import CURVE_RTTS_MS, PASSIVE, delay_check
from services.tune.plant import AXES, arm_models, axis_plant
from sim_hw.gravity import GravityModel

__all__ = ["DEFAULT_SAMPLES", "build_report", "find_check", "render_report"]

DEFAULT_SAMPLES = 200
_STYLE = {"PASS": "bold green", "FAIL": "bold red", "INFO": "cyan"}


def build_report(config, samples: int = DEFAULT_SAMPLES, config_path: str | None = None,
                 max_rtt_ms: float = 1000.0, seed: int = 0) -> dict:
    """Every check on ``config`` (a :class:`teleop_config.cell.CellConfig`)."""
    with GravityModel.for_slave(config.slave_site) as gravity:
        master, slave = arm_models(config, gravity)
        checks = stability_relation(config)
        checks.append(sigma_workspace(config, samples, seed, gravity))
    checks.append(limit_cycles(config, master))
    plants = {a: axis_plant(config, master, slave, a) for a in AXES}
    with single_blas_thread():
        checks.append(delay_check(config, plants, max_rtt_ms))
    failed = [c.name for c in checks if c.status == "FAIL"]
    n_checked = sum(c.status != "INFO" for c in checks)
    line = (f"{n_checked - len(failed)}/{n_checked} checks pass"
            + (f"; FAIL: {', '.join(failed)}" if failed else ""))
    return {
        "config": config_path,
        "cell": config.cell,
        "checks": [c.as_dict() for c in checks],
        "summary": {"passed": not failed, "failed": failed, "line": line,
                    "exit_code": 1 if failed else 0},
    }


def find_check(report: dict, name: str) -> dict:
    """The check called ``name`` in a :func:`build_report` dict."""
    for c in report["checks"]:
        if c["name"] == name:
            return c
    raise KeyError(f"no check {name!r}; have {[c['name'] for c in report['checks']]}")


def _num(v, fmt: str = ".4g") -> str:
    return "–" if v is None else format(v, fmt)


def _delay_tables(check: dict) -> list[Table]:
    v = check["values"]
    cases = Table(title=f"delay margin (linear lockstep model, {v['period_s'] * 1000:g} ms "
                        f"ticks)")
    for col in ("case", "m_m kg", "m_s kg", "margin ms", "at Hz", "ρ at margin", "peak |L|"):
        cases.add_column(col, justify="right" if col != "case" else "left")
    for c in v["cases"]:
        cases.add_row(c["case"], _num(c["master"]["mass_kg"], ".3g"),
                      _num(c["slave"]["mass_kg"], ".3g"), _num(c["rtt_ms"], "g"),
                      _num(c["frequency_hz"], ".3g"), _num(c["radius_at_margin"], ".6f"),
                      _num(c["loop_gain_peak"], ".3g"))
    rtts = sorted({r for r in (*CURVE_RTTS_MS, v["configured_rtt_ms"]) if r <= v["max_rtt_ms"]})
    curve = Table(title="spectral radius ρ by round trip (ms)")
    curve.add_column("case")
    for r in rtts:
        curve.add_column(f"{r:g}", justify="right")
    for c in v["cases"]:
        d = dict(c["spectral_radius_by_rtt"])
        curve.add_row(c["case"], *[_num(d.get(r), ".4f") for r in rtts])
    return [cases, curve]


def _joint_table(check: dict) -> Table:
    t = Table(title="preload describing function per master joint (eqs. 64-65)")
    for col in ("joint", "K_p N·m/rad", "K_v N·m·s/rad", "J_L kg·m²", "preload N·m",
                "limit cycle", "damping margin"):
        t.add_column(col, justify="right")
    for j in check["values"]["joints"]:
        if not j["actuated"]:
            t.add_row(str(j["joint"]), "–", "–", "–", "–", "not actuated", "–")
            continue
        cycle = (f"{j['amplitude_rad']:.3g} rad, {j['frequency_hz']:.3g} Hz"
                 if j["limit_cycle"] else "none")
        t.add_row(str(j["joint"]), _num(j["kp_nm_per_rad"], ".3g"),
                  _num(j["kv_nm_s_per_rad"], ".3g"), _num(j["inertia_kg_m2"], ".3g"),
                  _num(j["preload_nm"], ".3g"), cycle,
                  _num(j["damping_margin_nm_s_per_rad"], ".3g"))
    return t


def render_report(report: dict, console: Console | None = None) -> None:
    """Print ``report`` (from :func:`build_report`)."""
    console = console or Console()
    title = f"teleop tune · cell {report['cell']} · {report['config'] or 'default config'}"
    table = Table(title=title, show_lines=True)
    table.add_column("check")
    table.add_column("", justify="center")
    table.add_column("detail")
    for c in report["checks"]:
        table.add_row(c["name"], f"[{_STYLE[c['status']]}]{c['status']}[/]", c["detail"])
    console.print(table)
    console.print(_joint_table(find_check(report, "preload limit cycles (eqs. 64-65)")))
    delay = find_check(report, "delay margin")
    for t in _delay_tables(delay):
        console.print(t)
    p = delay["values"]["passivity"]
    state = "on" if p["enabled"] else "off (control.passivity.enabled)"
    console.print(f"Passivity layer {state}. With it the delay margin is {PASSIVE}; the "
                  f"cost: {p['transparency_cost']}.")
    style = "bold green" if report["summary"]["passed"] else "bold red"
    console.print(f"[{style}]{report['summary']['line']}[/]")
