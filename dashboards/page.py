"""The report page: the same content as Markdown (images linked beside it) and as a
standalone HTML file (images inlined as data URIs)."""

from __future__ import annotations

import base64
import html
from pathlib import Path

from teleop_records.summary import THRESHOLDS, format_value

__all__ = ["write_pages"]


def _fmt(value) -> str:
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {_fmt(v)}" for k, v in value.items()) + "}"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_fmt(v) for v in value) + "]"
    if isinstance(value, str):
        return value
    return format_value(value, missing="n/a")


def _scenario_run(summary: dict) -> bool:
    return (summary.get("verdict") or {}).get("source") == "scenario"


def _metric_rows(summary: dict) -> list[tuple[str, str, str, str]]:
    """Each metric with the demo's bound; in a scenario run the bounds do not apply (n/a):
    the scenario's assertions are the verdict."""
    rows = []
    scenario = _scenario_run(summary)
    for name, value in summary["metrics"].items():
        bound = THRESHOLDS.get(name)
        if bound is None:
            rows.append((name, _fmt(value), "", ""))
        elif scenario:
            rows.append((name, _fmt(value), f"n/a (demo: ≤ {bound})", "n/a"))
        else:
            verdict = "" if value is None else ("pass" if value <= bound else "FAIL")
            rows.append((name, _fmt(value), f"≤ {bound}", verdict))
    return rows


def _verdict_rows(summary: dict) -> tuple[str, list[str], list[tuple]]:
    """(title, header, rows) of the verdict: the scenario's assertions, or the demo bounds."""
    v = summary.get("verdict")
    if v is None:
        return "Verdict", ["", ""], []
    word = "PASSED" if v["passed"] else "FAILED"
    if v["source"] == "scenario":
        title = f"Verdict: {word} (scenario {v['name']}: its assertions)"
        rows = [(i["verdict"], i["name"], _fmt(i["value"]), _fmt(i["bound"]), i["note"])
                for i in v["items"]]
        return title, ["", "assertion", "value", "bound", "note"], rows
    title = f"Verdict: {word} (the demo's bounds: metrics below)"
    return title, ["", "metric beyond its bound"], [("FAIL", i["name"]) for i in v["items"]]


def _loop_rows(summary: dict) -> list[tuple[str, ...]]:
    keys = ("ticks", "period_p50_us", "period_p99_us", "compute_p50_us", "deadline_misses")
    return [(name, *(_fmt(s.get(k)) for k in keys)) for name, s in summary["loops"].items()]


def _sections(summary: dict, info: dict) -> list[tuple[str, list[str], list[tuple]]]:
    """(title, header, rows) of every table on the page."""
    run = [("recording", info["recording"]), ("application id", info["application_id"]),
           ("recording id", info["recording_id"]), ("motion", summary["motion"]),
           ("clock", summary["clock"]), ("ticks", str(summary["ticks"])),
           ("gaps (ticks missing)", info["gaps"])]
    states = [(str(s["tick"]), s["side"], s["change"]) for s in summary["states"]]
    rejected = [(svc, reason, str(n)) for svc, reasons in summary["rejected"].items()
                for reason, n in reasons.items()]
    metrics_title = "Metrics (computed from the recording)"
    if _scenario_run(summary):
        metrics_title += "; the demo's bounds do not apply to a scenario run"
    verdict = [_verdict_rows(summary)] if summary.get("verdict") else []
    return [
        *verdict,
        ("Run", ["", ""], run),
        (metrics_title, ["metric", "value", "bound", ""], _metric_rows(summary)),
        ("Loops", ["loop", "ticks", "period p50 µs", "period p99 µs", "compute p50 µs",
                   "deadline misses"], _loop_rows(summary)),
        ("State transitions", ["tick", "side", "change"], states),
        ("Rejected messages", ["service", "reason", "count"], rejected),
    ]


def _markdown(sections, images: list[Path]) -> str:
    out = ["# Teleoperation run report", ""]
    for title, header, rows in sections:
        out += [f"## {title}", ""]
        if not rows:
            out += ["(none)", ""]
            continue
        out.append("| " + " | ".join(header) + " |")
        out.append("|" + "---|" * len(header))
        out += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
        out.append("")
    out += ["## Plots", ""]
    out += [f"![{p.stem}]({p.name})\n" for p in images]
    return "\n".join(out)


def _html(sections, images: list[Path]) -> str:
    e = html.escape
    out = ["<!doctype html><html><head><meta charset='utf-8'>",
           "<title>Teleoperation run report</title><style>body{font-family:sans-serif;"
           "max-width:1000px;margin:auto}table{border-collapse:collapse;margin-bottom:1em}"
           "td,th{border:1px solid #ccc;padding:2px 8px;text-align:left}"
           "img{max-width:100%}</style></head><body><h1>Teleoperation run report</h1>"]
    for title, header, rows in sections:
        out.append(f"<h2>{e(title)}</h2>")
        if not rows:
            out.append("<p>(none)</p>")
            continue
        out.append("<table><tr>" + "".join(f"<th>{e(h)}</th>" for h in header) + "</tr>")
        out += ["<tr>" + "".join(f"<td>{e(str(c))}</td>" for c in row) + "</tr>"
                for row in rows]
        out.append("</table>")
    out.append("<h2>Plots</h2>")
    for p in images:
        data = base64.b64encode(p.read_bytes()).decode("ascii")
        out.append(f"<p><img alt='{e(p.stem)}' src='data:image/png;base64,{data}'></p>")
    out.append("</body></html>")
    return "\n".join(out)


def write_pages(out_dir: Path, summary: dict, info: dict, images: list[Path]) -> tuple[Path, Path]:
    """Write ``report.md`` and ``report.html`` into ``out_dir``; returns their paths."""
    sections = _sections(summary, info)
    md, page = out_dir / "report.md", out_dir / "report.html"
    md.write_text(_markdown(sections, images))
    page.write_text(_html(sections, images))
    return md, page
