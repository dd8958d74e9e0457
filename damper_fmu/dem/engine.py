"""The DEM's engine: which LAMMPS, whether it can run the DEM's inputs, and one run.

The DEM needs LAMMPS of :data:`MINIMUM_VERSION` or newer with the GRANULAR
package (``pair_style granular`` with ``coeff_restitution`` damping, ``fix
wall/gran granular``, ``create_atoms random ... overlap ... maxtry``). The PyPI
``lammps`` wheel (``pip install -e ".[dem]"``) is one; an older engine first on
``PATH`` (Debian 12's LAMMPS of 2022 is one) fails on those inputs with an
"Illegal ... command" deep inside a run, so :func:`check_engine` refuses it
once, before any work, in one line that names it and says how to install the
right one.
"""

from __future__ import annotations

import datetime
import functools
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

__all__ = ["DemError", "MINIMUM_VERSION", "INSTALL_HINT", "find_lammps", "engine_info",
           "check_engine", "engine_version", "run_engine", "environment"]

#: The oldest LAMMPS release the DEM's inputs are known to run on.
MINIMUM_VERSION = datetime.date(2023, 8, 2)
#: How to get a LAMMPS that can.
INSTALL_HINT = 'pip install -e ".[dem]" (the PyPI lammps and mpich wheels)'
_MONTHS = {m: i for i, m in enumerate(("Jan", "Feb", "Mar", "Apr", "May", "Jun", "Jul", "Aug",
                                       "Sep", "Oct", "Nov", "Dec"), start=1)}


class DemError(RuntimeError):
    """A DEM run that could not be done: no engine, an engine error, a bad setting.

    ``setting`` names the :class:`damper_fmu.dem.DemSettings` field of a bad
    setting (None otherwise), so that a command line can name its flag.
    """

    setting: str | None = None


def find_lammps() -> Path:
    """The LAMMPS executable: ``lmp`` beside this Python (the PyPI ``lammps`` wheel),
    else on PATH. Not checked: :func:`check_engine` does that."""
    here = Path(sys.executable).parent / "lmp"
    if here.is_file() and os.access(here, os.X_OK):
        return here
    found = shutil.which("lmp")
    if found is None:
        raise DemError(f"LAMMPS not found: no 'lmp' beside this Python nor on PATH (install "
                       f"it with: {INSTALL_HINT})")
    return Path(found)


def environment(lmp: Path) -> dict:
    """The environment of a LAMMPS run: one OpenMP thread, the engine's folder first on
    PATH (its mpiexec)."""
    env = dict(os.environ, OMP_NUM_THREADS="1")
    env["PATH"] = f"{Path(lmp).parent}{os.pathsep}{env.get('PATH', '')}"
    return env


@functools.lru_cache(maxsize=8)
def _help(lmp: str, stamp: float) -> str:
    try:
        done = subprocess.run([lmp, "-h"], capture_output=True, text=True, timeout=60,
                              env=environment(Path(lmp)))
    except (OSError, subprocess.TimeoutExpired) as err:
        raise DemError(f"LAMMPS at {lmp} does not run ({err}); install one with: "
                       f"{INSTALL_HINT}") from None
    return done.stdout


def engine_info(lmp: Path | None = None) -> dict:
    """``{"path", "version" (its line, e.g. '22 Jul 2025 - Update 4'), "date"
    (datetime.date or None), "packages" (set)}`` of a LAMMPS executable; read once
    per executable and modification time."""
    lmp = Path(lmp or find_lammps())
    text = _help(str(lmp), lmp.stat().st_mtime)
    version, date = "unknown version", None
    for line in text.splitlines():
        if "Large-scale Atomic/Molecular" in line and " - " in line:
            version = line.split(" - ", 1)[1].strip()
            found = re.match(r"(\d{1,2}) (\w{3}) (\d{4})", version)
            if found and found.group(2) in _MONTHS:
                date = datetime.date(int(found.group(3)), _MONTHS[found.group(2)],
                                     int(found.group(1)))
            break
    packages = set()
    if "Installed packages:" in text:
        block = text.split("Installed packages:", 1)[1].strip().split("\n\n", 1)[0]
        packages = set(block.split())
    return {"path": str(lmp), "version": version, "date": date, "packages": packages}


def check_engine(lmp: Path | None = None) -> Path:
    """The LAMMPS executable, refused (DemError, one line) if it is older than
    :data:`MINIMUM_VERSION` or has no GRANULAR package."""
    lmp = Path(lmp or find_lammps())
    info = engine_info(lmp)
    need = f"the DEM needs LAMMPS {MINIMUM_VERSION:%d %b %Y} or newer with the GRANULAR " \
           f"package; install it with: {INSTALL_HINT}"
    if info["date"] is None:
        raise DemError(f"LAMMPS at {lmp} ({info['version']}): its version cannot be read; "
                       + need)
    if info["date"] < MINIMUM_VERSION:
        raise DemError(f"LAMMPS at {lmp} is too old ({info['version']}): " + need)
    if "GRANULAR" not in info["packages"]:
        raise DemError(f"LAMMPS at {lmp} ({info['version']}) has no GRANULAR package: " + need)
    return lmp


def engine_version(lmp: Path | None = None) -> str:
    """LAMMPS's version line, e.g. 'LAMMPS 22 Jul 2025 - Update 4'."""
    return "LAMMPS " + engine_info(lmp)["version"]


def run_engine(script: str, folder: Path, mpi: int = 1, name: str = "in.dem") -> str:
    """Run a LAMMPS input in ``folder`` (its files are written there); the log's text.
    Raises DemError with LAMMPS's first ERROR line if it fails or does not print DONE."""
    lmp = check_engine()
    folder = Path(folder)
    (folder / name).write_text(script)
    log_name = Path(name).stem + ".log"
    cmd = [str(lmp), "-in", name, "-log", log_name, "-screen", "none", "-nocite"]
    if mpi > 1:
        launcher = shutil.which("mpiexec", path=environment(lmp)["PATH"])
        if launcher is None:
            raise DemError(f"mpi = {mpi}: no mpiexec beside {lmp}")
        cmd = [launcher, "-n", str(mpi)] + cmd
    done = subprocess.run(cmd, cwd=folder, capture_output=True, text=True,
                          env=environment(lmp))
    log_path = folder / log_name
    log = log_path.read_text() if log_path.exists() else ""
    if done.returncode != 0 or "DONE" not in log:
        errors = [line for line in log.splitlines() + done.stderr.splitlines()
                  if "ERROR" in line]
        raise DemError("LAMMPS failed: " + (errors[0] if errors else
                                             (done.stderr.strip() or "no output")[-300:]))
    return log
