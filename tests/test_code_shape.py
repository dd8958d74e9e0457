"""The code's shape: no import cycles between modules, no overlong functions."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("damper_fmu", "beam_host")
MAX_FUNCTION_LINES = 80


def _modules() -> dict:
    mods = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            name = ".".join(parts[:-1] if path.stem == "__init__" else parts)
            mods[name] = path
    mods["build_fmu"] = ROOT / "build_fmu.py"
    return mods


def _imports(name: str, path: Path, known) -> set:
    """Project modules imported anywhere in the file (function-level imports too)."""
    package = name if path.stem == "__init__" else name.rsplit(".", 1)[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                base = anchor + ("." + base if base else "")
            targets = [base] + [f"{base}.{a.name}" for a in node.names]
        else:
            continue
        found |= {t for t in targets if t in known and t != name}
    return found


def test_no_import_cycles():
    mods = _modules()
    graph = {n: _imports(n, p, mods) for n, p in mods.items()}
    # package __init__ files re-export their modules; an edge into a package's own
    # __init__ from inside it would be a cycle too, so they stay in the graph
    state, cycles = {}, []

    def visit(node, stack):
        state[node] = "open"
        for nxt in sorted(graph[node]):
            if state.get(nxt) == "open":
                cycles.append(stack[stack.index(nxt):] + [nxt])
            elif nxt not in state:
                visit(nxt, stack + [nxt])
        state[node] = "done"

    for node in sorted(graph):
        if node not in state:
            visit(node, [node])
    assert not cycles, "import cycles: " + "; ".join(" -> ".join(c) for c in cycles)


@pytest.mark.parametrize("name", sorted(_modules()))
def test_no_function_over_80_lines(name):
    path = _modules()[name]
    long = [f"{node.name} ({node.end_lineno - node.lineno + 1} lines)"
            for node in ast.walk(ast.parse(path.read_text()))
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
            and node.end_lineno - node.lineno + 1 > MAX_FUNCTION_LINES]
    assert not long, f"{path.name}: {', '.join(long)}"


def _third_party_imports(path: Path) -> set:
    """Top-level names of every module the file imports, anywhere in it."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
            found.add(node.module.split(".")[0])
    return found


def test_only_the_damper_tools_that_draw_import_matplotlib():
    """The figures are the host's (beam_host.reports.plots) and the characterisation and
    DEM commands'; no other module of damper_fmu imports matplotlib."""
    drawing = {"damper_fmu.characterize", "damper_fmu.dem_table"}
    offenders = [name for name, path in _modules().items()
                 if name.startswith("damper_fmu") and name not in drawing
                 and "matplotlib" in _third_party_imports(path)]
    assert not offenders, f"damper_fmu modules importing matplotlib: {offenders}"


#: layer -> the layers it must not import (beam_host's folders; docs/host.md)
FORBIDDEN = {"structures": {"dampers", "solvers", "experiments", "reports"},
             "dampers": {"structures", "solvers", "experiments", "reports"},
             "solvers": {"experiments", "reports"},
             "experiments": {"reports"}}


def _layer(name: str) -> str:
    parts = name.split(".")
    return parts[1] if parts[0] == "beam_host" and len(parts) > 2 else "top"


def test_each_layer_imports_only_what_its_rule_allows():
    mods = _modules()
    graph = {n: _imports(n, p, mods) for n, p in mods.items() if n.startswith("beam_host")}
    assert {_layer(n) for n in graph} >= {"top", *FORBIDDEN, "reports"}, sorted(graph)
    wrong = sorted(f"{a} -> {b}" for a, bs in graph.items() for b in bs
                   if b.startswith("beam_host") and _layer(b) in FORBIDDEN.get(_layer(a), ()))
    wrong += sorted(f"{a} -> {b}" for a, bs in graph.items() for b in bs
                    if _layer(b) == "reports" and _layer(a) == "top" and a != "beam_host.cli"
                    and a != "beam_host")
    assert not wrong, "imports across the layers' rule: " + "; ".join(wrong)
