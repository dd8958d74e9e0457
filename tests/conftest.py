"""Shared fixtures: one FMU built per test session (shared by pytest-xdist's
workers: the first to ask builds it under a lock, the others wait), extracted
once per worker."""

from __future__ import annotations

import fcntl
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def fmu_path(tmp_path_factory) -> Path:
    """The FMU built by ``python build_fmu.py --out DIR`` into a temporary DIR, once
    per session whatever the number of xdist workers."""
    base = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        base = base.parent                   # the session's folder, shared by workers
    out = base / "fmu-shared"
    with open(base / "fmu-shared.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        path = out / "ParticleDamper.fmu"
        if not path.is_file():
            done = subprocess.run([sys.executable, str(ROOT / "build_fmu.py"), "--out",
                                   str(out)], capture_output=True, text=True, cwd=ROOT)
            assert done.returncode == 0, f"build_fmu.py failed:\n{done.stdout}\n{done.stderr}"
            printed = Path(done.stdout.strip().splitlines()[-1])
            assert printed == path, f"build printed {printed}"
    return path


@pytest.fixture(scope="session", autouse=True)
def default_fmu(tmp_path_factory):
    """The default FMU (dist/ParticleDamper.fmu) built once, before any test: library
    calls never build it (only the command line's first use does), and the tests call
    the library without an FMU path. Under a lock shared by the xdist workers."""
    from damper_fmu.packaging.fmu_file import ensure_fmu

    base = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        base = base.parent
    with open(base / "default-fmu.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        return ensure_fmu()


@pytest.fixture(scope="session")
def fmu(fmu_path):
    """The built FMU extracted once (:class:`damper_fmu.importer.fmi.ExtractedFmu`)."""
    from damper_fmu.importer.fmi import ExtractedFmu

    with ExtractedFmu(fmu_path) as extracted:
        yield extracted


@pytest.fixture(scope="session")
def dem():
    """damper_fmu.dem with a usable LAMMPS; the test skips, saying why, without one
    (``pip install -e ".[dem]"``, which .ci/run does)."""
    module = pytest.importorskip("damper_fmu.dem")
    try:
        module.check_engine()
    except module.DemError as err:            # pragma: no cover - depends on the machine
        pytest.skip(f"no usable LAMMPS: {err}")
    return module
