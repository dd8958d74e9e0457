"""Build the particle-damper FMU: ``python -m damper_fmu build [--out DIR]``.

Writes ``DIR/ParticleDamper.fmu`` (default: the folder of
:func:`damper_fmu.packaging.fmu_file.default_fmu_path`) and prints its path. On top of
what pythonfmu writes, it adds units and unit definitions,
``InitialUnknowns`` and empty output dependencies, a generated
documentation page, and the portable binary:

- ``binaries/linux64/ParticleDamper.so``: the trampoline
  (``damper_fmu/packaging/native/trampoline.c``, compiled here), which finds a
  CPython >= 3.9 at run time and forwards the fmi2 calls to
- ``binaries/linux64/libnopd_pythonfmu.so``: pythonfmu's export library,
  with a soname of its own;
- ``binaries/win64/ParticleDamper.dll``: pythonfmu's Windows library as
  pythonfmu ships it (untested here).

Without a C compiler the plain pythonfmu FMU is built, with a warning: it
runs in Python importers (fmpy) only.
"""

from __future__ import annotations

import hashlib
import math
import html
import os
import shutil
import struct
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from pathlib import Path
from xml.dom.minidom import parseString
from xml.etree.ElementTree import Element, SubElement, tostring

from damper_fmu import __version__
from damper_fmu.component.interface import CALCULATED, INPUTS, OUTPUTS, PARAMETERS, UNITS
from damper_fmu.component.model import PARAMETER_INFO, DamperParameters, evaluate, particle_mass
from damper_fmu.component.table import TableError, read_table
from damper_fmu.tools.results import atomic_path

PACKAGE = Path(__file__).resolve().parents[1]
#: What ships inside the FMU: exactly the modules of this sub-package.
COMPONENT = PACKAGE / "component"
MODEL_NAME = "ParticleDamper"
#: Unique top-level names inside the FMU's resources/ (spec: interfaces).
RUNTIME_PACKAGE = "nopd_particle_damper"
SLAVE_MODULE = "nopd_particle_damper_slave"
#: The slave inside the component; the others are the runtime package.
SLAVE_FILE = "slave.py"
TRAMPOLINE = Path(__file__).resolve().parent / "native" / "trampoline.c"
EXPORT_LIB = "libnopd_pythonfmu.so"
#: The file inside the FMU naming what it was built from (see :func:`build_id`).
BUILD_ID_FILE = f"resources/{RUNTIME_PACKAGE}/BUILD_ID"


#: The CoSimulation capabilities both FMUs declare (damper-model.md section 7):
#: the whole state saved and restored (component/state.py), and no execution
#: tool: the model is inside the FMU, CPython is a library it loads.
CAPABILITIES = {"needsExecutionTool": "false", "canGetAndSetFMUstate": "true",
                "canSerializeFMUstate": "true"}


class BuildError(RuntimeError):
    """The FMU cannot be built; the message says why."""


class _Installed:
    """pythonfmu as installed: its version and package folder.

    Found through the distribution's metadata, not ``import pythonfmu``: in a
    process that has run a pythonfmu FMU, ``sys.modules["pythonfmu"]`` can be
    that FMU's bundled runtime, which has no binaries.
    """

    def __init__(self):
        from importlib import metadata

        try:
            dist = metadata.distribution("pythonfmu")
        except metadata.PackageNotFoundError:
            raise BuildError("pythonfmu is not installed (pip install pythonfmu==0.7.0)") \
                from None
        self.__version__ = dist.version
        self.root = Path(dist.locate_file("pythonfmu"))
        if not (self.root / "__init__.py").is_file():
            raise BuildError(f"pythonfmu {dist.version}: no package folder at {self.root}")


def installed_pythonfmu() -> _Installed:
    """The installed pythonfmu (``__version__``, ``root``: its package folder), read
    from its distribution without importing it; a BuildError if it is missing. The
    Structure FMU's build uses it too."""
    return _Installed()


def build_id() -> str:
    """A digest of everything the FMU is made of: the component's modules (the
    runtime package and the slave), the trampoline, this builder, pythonfmu's version
    and the package's."""
    digest = hashlib.sha256(f"{__version__} pythonfmu {installed_pythonfmu().__version__}".encode())
    for path in sorted(COMPONENT.glob("*.py")) + [TRAMPOLINE, Path(__file__)]:
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()[:20]


def declare_capabilities(root: Element) -> Element:
    """Set :data:`CAPABILITIES` on the model description ``root``'s CoSimulation."""
    cosim = root.find("CoSimulation")
    for name, value in CAPABILITIES.items():
        cosim.set(name, value)
    return root


def stage_resources(resources: Path) -> None:
    """Copy the component (its slave as the top-level module, the rest as the runtime
    package) and pythonfmu's runtime to resources/."""
    pythonfmu = installed_pythonfmu()
    pkg = resources / RUNTIME_PACKAGE
    pkg.mkdir(parents=True)
    for path in sorted(COMPONENT.glob("*.py")):
        if path.name != SLAVE_FILE:
            shutil.copy2(path, pkg / path.name)
    (pkg / "BUILD_ID").write_text(build_id() + "\n")
    shutil.copy2(COMPONENT / SLAVE_FILE, resources / f"{SLAVE_MODULE}.py")
    runtime = resources / "pythonfmu"
    runtime.mkdir()
    for src in pythonfmu.root.glob("*.py"):
        shutil.copy2(src, runtime / src.name)
    (resources / "slavemodule.txt").write_text(SLAVE_MODULE)


def model_description(resources: Path) -> Element:
    """The pythonfmu model description, completed (units, structure)."""
    from pythonfmu.builder import get_model_description

    name, root = get_model_description(resources / f"{SLAVE_MODULE}.py", SLAVE_MODULE,
                                       MODEL_NAME)
    if name != MODEL_NAME:
        raise BuildError(f"slave model name is {name!r}, expected {MODEL_NAME!r}")
    declare_capabilities(root)
    units = {n: u for table in (INPUTS, OUTPUTS, CALCULATED, PARAMETERS)
             for n, (u, *_) in table.items()}

    # UnitDefinitions right after CoSimulation (schema order).
    unit_defs = Element("UnitDefinitions")
    for unit, exps in UNITS.items():
        SubElement(SubElement(unit_defs, "Unit", name=unit), "BaseUnit",
                   {k: str(v) for k, v in exps.items()})
    children = list(root)
    position = [c.tag for c in children].index("CoSimulation") + 1
    root.insert(position, unit_defs)

    variables = root.find("ModelVariables")
    index = {}
    for i, sv in enumerate(variables, start=1):
        vname = sv.get("name")
        index[vname] = i
        if not sv.get("description"):
            raise BuildError(f"variable {vname!r} has no description")
        real = sv.find("Real")
        if real is not None:
            unit = units.get(vname)
            if unit is None:
                raise BuildError(f"variable {vname!r} has no unit in damper_fmu.component.interface")
            if unit:
                real.set("unit", unit)
        info = PARAMETER_INFO.get(vname)
        typed = real if real is not None else sv.find("Integer")
        if info is not None and typed is not None:   # the range, for importers to check
            for attr, bound in (("min", info.minimum), ("max", info.maximum)):
                if bound is not None:
                    typed.set(attr, str(int(bound)) if info.switch else repr(float(bound)))

    structure = root.find("ModelStructure")
    for unknown in structure.find("Outputs"):
        unknown.set("dependencies", "")   # outputs change only in doStep
    initial = SubElement(structure, "InitialUnknowns")
    for vname in sorted(list(OUTPUTS) + list(CALCULATED), key=index.get):
        SubElement(initial, "Unknown", index=str(index[vname]))
    return root


def documentation() -> str:
    """documentation/index.html: the variables, and a reference result computed by
    the model itself (default parameters, f = 12 Hz)."""
    def rows(table):
        return "\n".join(f"<tr><td><code>{html.escape(n)}</code></td><td>{html.escape(v[0])}"
                         f"</td><td>{html.escape(v[-1])}</td></tr>" for n, v in table.items())

    p = DamperParameters()
    reference = "\n".join(
        f"<tr><td>{V:g}</td>" + "".join(f"<td>{x:.6g}</td>" for x in
                                        (r.collision, r.friction, r.total))
        + "</tr>" for V, r in ((V, evaluate(p, V, 12.0)) for V in (0.001, 0.01, 0.1)))
    sections = [("Inputs", INPUTS), ("Parameters", PARAMETERS), ("Outputs", OUTPUTS),
                ("Calculated parameters", CALCULATED)]
    tables = "\n".join(f"<h2>{title}</h2><table><tr><th>name</th><th>unit</th>"
                       f"<th>description</th></tr>\n{rows(t)}</table>" for title, t in sections)
    return f"""<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>{MODEL_NAME} {__version__}</title></head><body>
<h1>{MODEL_NAME} {__version__}: a powder-filled hole (non-obstructive particle damping)</h1>
<p>One instance is one hole. Lei &amp; Wu's gas-solid flow model: the collision and friction
viscosities of the powder give an equivalent viscous damping c_eq(V, f) (eqs 5-14),
split between the hole's bottom and wall by Janssen's theory (eqs 15-22), with the
errata E1-E4 of the project's specification. The force on the structure is -c_eq v.
FMI 2.0 co-simulation, built with pythonfmu; the binary finds a CPython &ge; 3.9 with a
shared libpython at run time (or uses the importer's own).</p>
{tables}
<h2>Reference result</h2>
<p>Default parameters, f = 12 Hz, instantaneous amplitude (amplitude_mode = 1):
particle_mass = {particle_mass(p):.6g} kg.</p>
<table><tr><th>V [m/s]</th><th>damping_collision</th><th>damping_friction</th>
<th>damping [N.s/m]</th></tr>
{reference}</table>
</body></html>
"""


def _run(cmd: list) -> None:
    try:
        done = subprocess.run(cmd, capture_output=True, text=True)
    except OSError as err:
        raise BuildError(f"cannot run {cmd[0]}: {err}") from None
    if done.returncode != 0:
        said = " / ".join(line.strip() for line in done.stderr.splitlines() if line.strip())
        raise BuildError(f"{Path(str(cmd[0])).name} failed (status {done.returncode}): {said}")


def _patchelf() -> str | None:
    found = shutil.which("patchelf")
    local = Path(sys.executable).parent / "patchelf"
    return found or (str(local) if local.exists() else None)


def _build_interpreter() -> tuple:
    """(libpython, home) of the interpreter running the build, ("", "") without a
    shared library: the trampoline's second choice at run time."""
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        return "", ""
    lib = Path(sysconfig.get_config_var("LIBDIR") or "") / \
        (sysconfig.get_config_var("INSTSONAME") or "")
    if not lib.is_file():
        return "", ""
    home = sys.base_prefix if sys.base_prefix == sys.base_exec_prefix \
        else f"{sys.base_prefix}:{sys.base_exec_prefix}"
    return str(lib), home


def symbol_address(library: Path, name: str) -> int:
    """The address (relative to the load base) of the function ``name`` in the
    ELF64 little-endian ``library``'s symbol table, hidden symbols included;
    0 if it has none (stripped, or no such function)."""
    data = Path(library).read_bytes()
    if data[:4] != b"\x7fELF" or data[4] != 2 or data[5] != 1:
        return 0
    shoff, = struct.unpack_from("<Q", data, 0x28)
    shentsize, shnum = struct.unpack_from("<HH", data, 0x3A)
    sections = [struct.unpack_from("<IIQQQQIIQQ", data, shoff + i * shentsize)
                for i in range(shnum)]
    for _, kind, _, _, offset, size, link, _, _, entsize in sections:
        if kind != 2 or entsize != 24:            # SHT_SYMTAB, Elf64_Sym
            continue
        strings = sections[link][4]
        for at in range(offset, offset + size, entsize):
            where, info, _, shndx, value, _ = struct.unpack_from("<IBBHQQ", data, at)
            end = data.index(b"\0", strings + where)
            if info & 0xF == 2 and shndx != 0 and data[strings + where:end] == name.encode():
                return value                          # STT_FUNC, defined
    return 0


def bounds_header(root: Element) -> str:
    """The C header of the trampoline's ranges (trampoline.c, "The ranges"): the
    min/max of every parameter and input of the model description ``root``."""
    tables = {"Real": [], "Integer": []}
    for sv in root.find("ModelVariables"):
        if sv.get("causality") not in ("parameter", "input"):
            continue
        for kind, rows in tables.items():
            typed = sv.find(kind)
            if typed is None or (typed.get("min") is None and typed.get("max") is None):
                continue
            lo = float(typed.get("min", "-inf"))
            hi = float(typed.get("max", "inf"))
            c = [("-__builtin_inf()" if math.isinf(v) and v < 0 else "__builtin_inf()"
                  if math.isinf(v) else repr(v)) for v in (lo, hi)]
            rows.append(f'    {{{sv.get("valueReference")}u, {c[0]}, {c[1]}, '
                        f'"{sv.get("name")}"}},')
    # no #include: the header comes before trampoline.c's _GNU_SOURCE
    out = ["#define NOPD_HAVE_BOUNDS 1",
           "typedef struct { unsigned int vr; double lo, hi; const char *name; } nopd_bound;"]
    for kind, name in (("Real", "real"), ("Integer", "integer")):
        rows = tables[kind] or ['    {0u, 0.0, 0.0, 0},']
        out += [f"static const nopd_bound nopd_{name}_bounds[] = {{", *rows, "};",
                f"#define NOPD_N_{name.upper()} {len(tables[kind])}"]
    return "\n".join(out) + "\n"


def build_binaries(linux64: Path, export_library: Path, model: str = MODEL_NAME,
                   export_lib: str = EXPORT_LIB, xml: Element | None = None) -> str | None:
    """The trampoline as ``<model>.so`` and the export library beside it, as
    ``export_lib`` (its file name and soname); with ``xml`` (the model
    description) the trampoline enforces its min/max (:func:`bounds_header`).

    Returns None on success, else the reason the trampoline could not be
    compiled (the caller then ships the plain export library).
    """
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not cc:
        return "no C compiler (cc/gcc) found"
    exported = linux64 / export_lib
    shutil.copy2(export_library, exported)
    patchelf = _patchelf()
    if patchelf:        # a soname of its own: never mistaken for another FMU's copy
        _run([patchelf, "--set-soname", export_lib, str(exported)])
    lib, home = _build_interpreter()
    # the exit-time reset the trampoline makes first (trampoline.c, "The exit")
    finalize = symbol_address(exported, "finalizePythonInterpreter")
    with tempfile.TemporaryDirectory(prefix="nopd_bounds_") as tmp:
        extra = []
        if xml is not None:
            header = Path(tmp) / "bounds.h"
            header.write_text(bounds_header(xml))
            extra = ["-include", str(header)]
        _run([cc, "-shared", "-fPIC", "-O2", "-fvisibility=hidden", *extra, "-o",
              str(linux64 / f"{model}.so"), str(TRAMPOLINE), "-ldl", "-lpthread",
              "-Wl,--as-needed", f'-DNOPD_BUILD_LIBPYTHON="{lib}"',
              f'-DNOPD_BUILD_HOME="{home}"', f'-DNOPD_MODEL="{model}"',
              f'-DNOPD_EXPORT_LIB="{export_lib}"', f"-DNOPD_FINALIZE_OFFSET={finalize:#x}"])
    return None


def stage_binaries(stage: Path, pythonfmu, portable: bool, model: str = MODEL_NAME,
                   export_lib: str = EXPORT_LIB, xml: Element | None = None) -> None:
    """binaries/ of an FMU of pythonfmu's export library: the trampoline (enforcing
    ``xml``'s min/max) and the library (``portable``), else the library itself;
    and pythonfmu's win64 one."""
    shipped = pythonfmu.root / "resources" / "binaries"
    linux = shipped / "linux64" / "libpythonfmu-export.so"
    if not linux.exists():
        raise BuildError(f"pythonfmu {pythonfmu.__version__} ships no linux64 binary "
                         f"({linux} is missing)")
    linux64 = stage / "binaries" / "linux64"
    linux64.mkdir(parents=True)
    skipped = build_binaries(linux64, linux, model, export_lib, xml) if portable \
        else "asked for (portable=False)"
    if skipped:
        shutil.copy2(linux, linux64 / f"{model}.so")
        print(f"warning: built the plain pythonfmu FMU: {skipped}. It runs in Python "
              "FMI importers (fmpy) only; C/C++ importers need the build interpreter's "
              "libpython in LD_PRELOAD.", file=sys.stderr)
    windows = shipped / "win64" / "pythonfmu-export.dll"
    if windows.exists():
        (stage / "binaries" / "win64").mkdir()
        shutil.copy2(windows, stage / "binaries" / "win64" / f"{model}.dll")


def build(out_dir: Path, portable: bool = True, table: Path | None = None) -> Path:
    """Build the FMU into ``out_dir``; return its path.

    ``portable=False`` ships pythonfmu's export library itself as the binary
    (what a build without a C compiler gives; the benchmarks compare it).
    ``table`` (a describing-function CSV, checked here) is embedded as
    resources/table.csv, the table of ``bed_model = 2`` when ``table_file`` is
    empty.

    Raises
    ------
    BuildError
        If it cannot be built (no pythonfmu, a failing compiler, not Linux, a
        malformed table).
    """
    pythonfmu = installed_pythonfmu()
    if table is not None:
        try:
            read_table(table)
        except TableError as err:
            raise BuildError(f"--table: {err}") from None
    if not sys.platform.startswith("linux"):
        raise BuildError(f"building on {sys.platform} is not supported; Linux only")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / f"{MODEL_NAME}.fmu"
    with tempfile.TemporaryDirectory(prefix="nopd_fmu_") as tmp:
        stage = Path(tmp) / "fmu"
        resources = stage / "resources"
        stage_resources(resources)
        if table is not None:
            shutil.copy2(table, resources / "table.csv")
        xml = model_description(resources)
        stage_binaries(stage, pythonfmu, portable, xml=xml)
        (stage / "documentation").mkdir()
        (stage / "documentation" / "index.html").write_text(documentation())
        return write_fmu(stage, xml, target)


def write_fmu(stage: Path, xml: Element, target: Path) -> Path:
    """Write ``xml`` as the staged FMU's modelDescription.xml and zip ``stage``
    into ``target`` atomically (no __pycache__); return ``target``."""
    (stage / "modelDescription.xml").write_bytes(
        parseString(tostring(xml, "UTF-8")).toprettyxml(encoding="UTF-8"))
    with atomic_path(target) as partial, \
            zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as zf:
        for f in sorted(stage.rglob("*")):
            if f.is_file() and "__pycache__" not in f.parts:
                zf.write(f, f.relative_to(stage).as_posix())
    return target
