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


def test_only_the_figure_saver_imports_matplotlib():
    """One figure saver for both packages (damper_fmu.tools.figures, which imports
    matplotlib when a figure is drawn); no other module of damper_fmu imports it."""
    drawing = {"damper_fmu.tools.figures"}
    offenders = [name for name, path in _modules().items()
                 if name.startswith("damper_fmu") and name not in drawing
                 and "matplotlib" in _third_party_imports(path)]
    assert not offenders, f"damper_fmu modules importing matplotlib: {offenders}"


#: beam_host's layers, bottom first: each may import only those before it (docs/host.md)
LAYERS = ("errors", "files", "case", "structures", "dampers", "solvers", "runtime",
          "experiments", "design", "random_vibration", "interop", "reports", "commands", "cli")


def _layer(name: str) -> str:
    """beam_host.X and beam_host.X.Y are layer X; the package front is "top"."""
    parts = name.split(".")
    return parts[1] if parts[0] == "beam_host" and len(parts) > 1 else "top"


def _graph() -> dict:
    mods = _modules()
    return {n: _imports(n, p, mods) for n, p in mods.items()}


def test_each_layer_imports_only_the_layers_below_it():
    graph = {n: bs for n, bs in _graph().items() if n.startswith("beam_host")}
    layers = {_layer(n) for n in graph} - {"top", "__main__"}
    assert layers == set(LAYERS), sorted(layers ^ set(LAYERS))
    wrong = sorted(f"{a} -> {b}" for a, bs in graph.items() for b in bs
                   if b.startswith("beam_host.") and _layer(a) in LAYERS
                   and LAYERS.index(_layer(b)) > LAYERS.index(_layer(a)))
    assert not wrong, "imports against the layers' order: " + "; ".join(wrong)


#: what ships inside the FMU; the host reaches it only through the component's front
INTERNALS = tuple(f"damper_fmu.component.{m}" for m in
                  ("bed", "table", "dynamics", "slave", "interface"))


def test_the_host_talks_to_the_damper_only_through_its_public_names():
    wrong = sorted(f"{a} -> {b}" for a, bs in _graph().items() if a.startswith("beam_host")
                   for b in bs if b.startswith(INTERNALS))
    assert not wrong, "host modules importing the damper component's internals: " + \
        "; ".join(wrong)


def _function_level_imports() -> list:
    out = []
    for name, path in _modules().items():
        for node in ast.walk(ast.parse(path.read_text())):
            if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            for sub in ast.walk(node):
                own = isinstance(sub, ast.ImportFrom) and (
                    sub.level or (sub.module or "").split(".")[0] in PACKAGES) or \
                    isinstance(sub, ast.Import) and any(a.name.split(".")[0] in PACKAGES
                                                        for a in sub.names)
                if own:
                    out.append(f"{name}:{sub.lineno}")
    return sorted(set(out))


def test_the_project_imports_its_own_modules_at_the_top():
    """At most 20 function-level imports of the project's own modules (the lazy ones a
    command line needs, an optional engine's); the graph then shows every edge."""
    found = _function_level_imports()
    assert len(found) <= 20, f"{len(found)} function-level imports: {', '.join(found)}"


def test_no_module_is_over_500_lines():
    long = {n: len(p.read_text().splitlines()) for n, p in _modules().items()}
    over = sorted(f"{n} ({k} lines)" for n, k in long.items() if k > 500)
    assert not over, "modules over 500 lines: " + ", ".join(over)


def test_no_function_takes_a_runtime_with_an_fmu_path_or_a_backend():
    """The runtime has the FMU, the case the backend: a function takes one handle."""
    bad = []
    for name, path in _modules().items():
        if not name.startswith("beam_host"):
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                args = {a.arg for a in node.args.args + node.args.kwonlyargs}
                if args & {"runtime", "rig"} and args & {"fmu_path", "fmu", "backend"}:
                    bad.append(f"{name}.{node.name}")
    assert not bad, "functions with a runtime and an FMU path or a backend: " + ", ".join(bad)


#: the choice tables, each assigned at module level in exactly one module
CHOICES = ("BACKENDS", "COUPLINGS", "INTEGRATORS", "BED_MODELS", "DWELLS", "METHODS")


def test_each_choice_table_is_defined_once():
    where = {c: [] for c in CHOICES}
    for name, path in _modules().items():
        for node in ast.parse(path.read_text()).body:
            if isinstance(node, ast.Assign):
                for target in node.targets:
                    if isinstance(target, ast.Name) and target.id in where:
                        where[target.id].append(name)
    assert all(len(mods) == 1 for mods in where.values()), where


def test_the_damper_package_keeps_a_room_per_concept():
    """damper_fmu/ holds its concepts' sub-packages (component, dem, packaging,
    importer, shaker, tools) and, flat, only its front and its command line."""
    flat = sorted(p.name for p in (ROOT / "damper_fmu").glob("*.py"))
    assert flat == ["__init__.py", "__main__.py"], flat


def test_one_job_runner_for_both_packages():
    """Processes and Dask are started in one place, damper_fmu.tools.jobs (the
    cluster's address is checked beside it, damper_fmu.tools.cluster)."""
    runners = {"concurrent", "multiprocessing", "dask", "distributed"}
    found = sorted(name for name, path in _modules().items()
                   if runners & _third_party_imports(path))
    assert found == ["damper_fmu.tools.cluster", "damper_fmu.tools.jobs"], found


def test_a_command_is_one_module_and_one_registry_line():
    """Each command states its Command, its options and its run in its own module of
    beam_host.commands, listed once in the registry; the CLI only parses and
    dispatches (under 300 lines)."""
    import importlib

    from beam_host.commands import NAMES

    modules = sorted(p.stem for p in (ROOT / "beam_host" / "commands").glob("*.py")
                     if p.stem not in ("__init__", "command", "options"))
    assert sorted(n.replace("-", "_") for n in NAMES) == modules, (NAMES, modules)
    for name in NAMES:
        module = importlib.import_module(f"beam_host.commands.{name.replace('-', '_')}")
        assert module.COMMAND.name == name and callable(module.run), name
    lines = len((ROOT / "beam_host" / "cli.py").read_text().splitlines())
    assert lines < 300, f"beam_host/cli.py: {lines} lines"


def test_every_name_the_host_package_offers_resolves():
    """beam_host's front imports its names lazily, each from its module's place."""
    import beam_host

    missing = [n for n in beam_host.__all__ if getattr(beam_host, n, None) is None]
    assert not missing, missing


def _float_parameters() -> tuple:
    """(documented, all): the float parameters of public functions and dataclass
    fields, and those whose docstring entry (numpydoc ``name : type`` or an inline
    mention) gives a unit in brackets, [Hz] or [-]."""
    import re

    def entry(doc: str, name: str):
        lines = doc.splitlines()
        for i, line in enumerate(lines):
            text = line.strip()
            if re.match(r"^[\w, ]+ :", text) and name in [x.strip() for x in
                                                          text.split(":")[0].split(",")]:
                indent, block = len(line) - len(line.lstrip()), [text]
                for more in lines[i + 1:]:
                    if more.strip() and len(more) - len(more.lstrip()) <= indent:
                        break
                    block.append(more.strip())
                return " ".join(block)
        found = re.search(rf"``{name}``[^.;\n]*?\[[^\]]+\]|\b{name}\b[^.;\n]{{0,40}}\[[^\]]+\]",
                          doc)
        return found.group(0) if found else None

    def floaty(annotation) -> bool:
        return annotation is not None and re.search(r"\bfloat\b", ast.unparse(annotation))

    def has_unit(text) -> bool:
        return text is not None and re.search(r"\[[^\]]*\]", text) is not None

    documented = total = 0
    for path in _modules().values():
        source = path.read_text()
        for node in ast.walk(ast.parse(source)):
            if isinstance(node, ast.FunctionDef) and not node.name.startswith("_"):
                doc = ast.get_docstring(node) or ""
                for a in node.args.args + node.args.kwonlyargs:
                    if a.arg not in ("self", "cls") and floaty(a.annotation):
                        total += 1
                        documented += has_unit(entry(doc, a.arg))
            elif isinstance(node, ast.ClassDef) and not node.name.startswith("_") and any(
                    "dataclass" in ast.unparse(d) for d in node.decorator_list):
                doc = ast.get_docstring(node) or ""
                for item in node.body:
                    if isinstance(item, ast.AnnAssign) and isinstance(item.target, ast.Name) \
                            and floaty(item.annotation):
                        total += 1
                        line = source.splitlines()[item.lineno - 1]
                        documented += has_unit(entry(doc, item.target.id)) or \
                            re.search(r"#.*\[[^\]]+\]", line) is not None
    return documented, total


def test_nine_float_parameters_in_ten_carry_their_unit():
    documented, total = _float_parameters()
    assert documented >= 0.9 * total, \
        f"{documented} of {total} float parameters give their unit ({documented / total:.0%})"
