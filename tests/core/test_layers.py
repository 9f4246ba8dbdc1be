"""The import arrows of docs/architecture.md, "Layers", read from the source (every import
statement, at a module's top or inside a function)."""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

#: The repository: the nearest parent holding pyproject.toml (wherever this file is moved).
ROOT = next(p for p in Path(__file__).resolve().parents if (p / "pyproject.toml").exists())
PACKAGES = ("teleop_core", "teleop_wire", "teleop_kernels", "sim_hw", "teleop_records",
            "teleop_config", "services", "dashboards")


def _module(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path) -> set[str]:
    """Project modules ``path`` imports (``from a.b import c`` counts ``a.b``, and ``a.b.c``
    when that is a module)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module)
            out.update(f"{node.module}.{a.name}" for a in node.names)
    return {m for m in out if m.split(".")[0] in PACKAGES and m in GRAPH}


def _top_level(path: Path) -> set[str]:
    """The top-level names of every package or module ``path`` imports (absolute imports)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module.split(".")[0])
    return out


def _graph() -> dict[str, Path]:
    return {_module(p): p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py")}


GRAPH = _graph()
IMPORTS = {name: _imports(path) for name, path in GRAPH.items()}


def _in(name: str, package: str) -> bool:
    return name == package or name.startswith(package + ".")


def _closure(start: str) -> set[str]:
    """Every module ``start`` may load: its imports, their packages' ``__init__``, theirs."""
    seen, todo = set(), [start]
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        parts = name.split(".")
        todo.extend(".".join(parts[:i]) for i in range(1, len(parts)))
        todo.extend(IMPORTS.get(name, ()))
    return seen


#: docs/architecture.md's chain, lowest first: a package imports only those before it.
CHAIN = ("teleop_core", "teleop_wire", "teleop_kernels", "sim_hw", "teleop_records",
         "teleop_config", "dashboards", "services")


def test_every_import_points_down_the_chain():
    rank = {pkg: i for i, pkg in enumerate(CHAIN)}
    up = {(name, d) for name, deps in IMPORTS.items() for d in deps
          if rank[d.split(".")[0]] > rank[name.split(".")[0]]}
    assert up == set()


def test_the_core_imports_no_other_package_of_the_project():
    for name, deps in IMPORTS.items():
        if _in(name, "teleop_core"):
            assert {d for d in deps if not _in(d, "teleop_core")} == set(), name


def test_the_wire_protocol_imports_only_numpy_pydantic_and_the_core():
    allowed = {"numpy", "pydantic", "pydantic_core", "teleop_core", "teleop_wire"}
    for name, path in GRAPH.items():
        if _in(name, "teleop_wire"):
            assert _top_level(path) - allowed - sys.stdlib_module_names == set(), name


def test_of_the_kernels_only_the_compiled_decode_checks_read_the_wire_protocol():
    readers = {name for name, deps in IMPORTS.items() if _in(name, "teleop_kernels")
               and any(_in(d, "teleop_wire") for d in deps)}
    assert readers == {"teleop_kernels.wire"}


@pytest.mark.parametrize("leaf", ["teleop_records", "teleop_config"])
def test_the_leaves_import_neither_services_nor_dashboards(leaf):
    for name, deps in IMPORTS.items():
        if _in(name, leaf):
            assert not {d for d in deps if _in(d, "services") or _in(d, "dashboards")}, name


def test_dashboards_imports_nothing_of_services():
    found = {(name, d) for name, deps in IMPORTS.items() if _in(name, "dashboards")
             for d in deps if _in(d, "services")}
    assert found == set()


def test_the_cell_config_loads_neither_services_nor_dashboards():
    loaded = _closure("teleop_config.cell")
    assert not {m for m in loaded if _in(m, "dashboards") or _in(m, "services")}
    assert {"teleop_core", "sim_hw", "teleop_records"} <= {m.split(".")[0] for m in loaded}


def test_faults_do_not_import_the_processes():
    assert not {d for name, deps in IMPORTS.items() if _in(name, "services.faults")
                for d in deps if _in(d, "services.procs")}


def test_services_call_into_dashboards_only_from_these_modules():
    callers = {name for name, deps in IMPORTS.items() if _in(name, "services")
               and any(_in(d, "dashboards") for d in deps)}
    assert callers == {
        "services.procs.recorder_cell",  # the recorder process
        "services.procs.recorder_reference",  # the recording of a reference run
        "services.cli", "services.scenario.cli",  # replay and report commands (lazy)
        "services.scenario.feature_figures", "services.scenario.delay_figure",
        "services.tune.figure",  # matplotlib figures (dashboards.plots)
        "services.bench.recorder",  # the sink's benchmark
    }


def test_no_module_of_services_logs_to_rerun():
    for name, path in GRAPH.items():
        if _in(name, "services"):
            assert "import rerun" not in path.read_text(), name


def _module_imports(path: Path) -> set[str]:
    """Like :func:`_imports`, but ``from a.b import c`` of a module ``c`` counts only
    ``a.b.c``: importing a submodule through its package is not an arrow to the package."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            subs = {f"{node.module}.{a.name}" for a in node.names} & GRAPH.keys()
            out.update(subs or {node.module})
            if len(subs) < len(node.names):
                out.add(node.module)
    return {m for m in out if m in GRAPH}


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle of ``graph`` (a path that returns to its start), or None."""
    state: dict[str, int] = {}  # 1: on the path, 2: done

    def visit(name: str, path: list[str]) -> list[str] | None:
        state[name] = 1
        for dep in sorted(graph[name]):
            if state.get(dep) == 1:
                return path[path.index(dep):] + [dep]
            if dep not in state and (found := visit(dep, path + [dep])):
                return found
        state[name] = 2
        return None

    for start in sorted(graph):
        if start not in state and (found := visit(start, [start])):
            return found
    return None


def test_no_module_imports_itself_through_others():
    graph = {name: _module_imports(path) - {name} for name, path in GRAPH.items()}
    assert _cycle(graph) is None


def test_the_cycle_finder_finds_one():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": set()}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set()}) is None
