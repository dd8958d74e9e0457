"""Build the particle-damper FMU: ``python -m damper_fmu build [--out DIR]``.

Writes ``DIR/ParticleDamper.fmu`` (default: :func:`damper_fmu.fmu_file.default_fmu_path`'s
folder) and prints its path.
On top of what pythonfmu writes, it adds units and unit definitions,
``InitialUnknowns`` and empty output dependencies, and, where a C compiler
and a shared libpython exist, a loader shim that lets C/C++ importers load
the FMU without ``LD_PRELOAD`` (see ``damper_fmu/native/python_loader.c``).
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from pathlib import Path
from xml.dom.minidom import parseString
from xml.etree.ElementTree import Element, SubElement, tostring

PACKAGE = Path(__file__).resolve().parent
MODEL_NAME = "ParticleDamper"
#: Unique top-level names inside the FMU's resources/ (spec: interfaces).
RUNTIME_PACKAGE = "nopd_particle_damper"
SLAVE_MODULE = "nopd_particle_damper_slave"
#: The standard-library-only modules shipped in the FMU.
RUNTIME_MODULES = ("__init__.py", "model.py", "dynamics.py", "interface.py")
LOADER = "libnopd_python_loader.so"


class BuildError(RuntimeError):
    """The FMU cannot be built; the message says why."""


def stage_resources(resources: Path) -> None:
    """Copy the slave, the physics package and pythonfmu's runtime to resources/."""
    import pythonfmu

    pkg = resources / RUNTIME_PACKAGE
    pkg.mkdir(parents=True)
    for name in RUNTIME_MODULES:
        shutil.copy2(PACKAGE / name, pkg / name)
    shutil.copy2(PACKAGE / "slave.py", resources / f"{SLAVE_MODULE}.py")
    runtime = resources / "pythonfmu"
    runtime.mkdir()
    for src in Path(pythonfmu.__file__).parent.glob("*.py"):
        shutil.copy2(src, runtime / src.name)
    (resources / "slavemodule.txt").write_text(SLAVE_MODULE)
    docs = PACKAGE.parent / "docs" / "damper-model.md"
    if docs.exists():
        (resources.parent / "documentation").mkdir()
        shutil.copy2(docs, resources.parent / "documentation" / "damper-model.md")


def model_description(resources: Path) -> Element:
    """The pythonfmu model description, completed (units, structure)."""
    from pythonfmu.builder import get_model_description

    from .interface import CALCULATED, INPUTS, OUTPUTS, PARAMETERS, UNITS

    name, root = get_model_description(resources / f"{SLAVE_MODULE}.py", SLAVE_MODULE,
                                       MODEL_NAME)
    if name != MODEL_NAME:
        raise BuildError(f"slave model name is {name!r}, expected {MODEL_NAME!r}")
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
                raise BuildError(f"variable {vname!r} has no unit in damper_fmu.interface")
            if unit:
                real.set("unit", unit)

    structure = root.find("ModelStructure")
    for unknown in structure.find("Outputs"):
        unknown.set("dependencies", "")   # outputs change only in doStep
    initial = SubElement(structure, "InitialUnknowns")
    for vname in sorted(list(OUTPUTS) + list(CALCULATED), key=index.get):
        SubElement(initial, "Unknown", index=str(index[vname]))
    return root


def _run(cmd: list) -> None:
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise BuildError(f"{' '.join(map(str, cmd))} failed:\n{done.stderr.strip()}")


def _patchelf() -> str | None:
    found = shutil.which("patchelf")
    local = Path(sys.executable).parent / "patchelf"
    return found or (str(local) if local.exists() else None)


def build_loader(binary: Path, workdir: Path) -> str | None:
    """Compile the loader shim next to ``binary`` and make the binary need it.

    Returns None on success, else the reason it was skipped.
    """
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not cc:
        return "no C compiler (cc/gcc) found"
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        return "this Python has no shared libpython to link against"
    patchelf = _patchelf()
    if not patchelf:
        return "patchelf not found (pip install patchelf)"
    libdir = sysconfig.get_config_var("LIBDIR")
    soname = sysconfig.get_config_var("INSTSONAME")
    libpython = Path(libdir) / soname
    if not libpython.exists():
        return f"shared libpython {libpython} does not exist"
    ldlib = sysconfig.get_config_var("LDLIBRARY")           # libpython3.11.so
    link_name = ldlib[3:].split(".so")[0]                   # python3.11
    loader = binary.parent / LOADER
    _run([cc, "-shared", "-fPIC", "-O2", "-o", str(loader),
          str(PACKAGE / "native" / "python_loader.c"),
          f"-I{sysconfig.get_paths()['include']}", f"-L{libdir}", f"-l{link_name}",
          f"-Wl,-rpath,{libdir}", "-ldl",
          f'-DNOPD_LIBPYTHON="{libpython}"', f'-DNOPD_PYTHON_HOME="{sys.base_prefix}"'])
    _run([patchelf, "--add-needed", LOADER, str(binary)])
    _run([patchelf, "--set-rpath", "$ORIGIN", str(binary)])
    return None


def build(out_dir: Path) -> Path:
    """Build the FMU into ``out_dir``; return its path."""
    import pythonfmu

    if not sys.platform.startswith("linux"):
        raise BuildError(f"building on {sys.platform} is not supported; Linux only")
    src_binary = Path(pythonfmu.__file__).parent / "resources" / "binaries" / "linux64" \
        / "libpythonfmu-export.so"
    if not src_binary.exists():
        raise BuildError(f"pythonfmu {pythonfmu.__version__} ships no linux64 binary "
                         f"({src_binary} is missing)")
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / f"{MODEL_NAME}.fmu"
    with tempfile.TemporaryDirectory(prefix="nopd_fmu_") as tmp:
        stage = Path(tmp) / "fmu"
        resources = stage / "resources"
        stage_resources(resources)
        xml = model_description(resources)
        binary = stage / "binaries" / "linux64" / f"{MODEL_NAME}.so"
        binary.parent.mkdir(parents=True)
        shutil.copy2(src_binary, binary)
        skipped = build_loader(binary, Path(tmp))
        if skipped:
            print(f"warning: built the plain pythonfmu FMU: {skipped}. It runs in Python "
                  "FMI importers (fmpy); C/C++ importers need libpython in LD_PRELOAD.",
                  file=sys.stderr)
        (stage / "modelDescription.xml").write_bytes(
            parseString(tostring(xml, "UTF-8")).toprettyxml(encoding="UTF-8"))
        partial = out_dir / f".{MODEL_NAME}.fmu.partial"
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as zf:
            for f in sorted(stage.rglob("*")):
                if f.is_file() and "__pycache__" not in f.parts:
                    zf.write(f, f.relative_to(stage).as_posix())
        os.replace(partial, target)
    return target
