"""Shared fixtures: one FMU built per test session, extracted once."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def fmu_path(tmp_path_factory) -> Path:
    """The FMU built by ``python build_fmu.py --out DIR`` into a temporary DIR."""
    out = tmp_path_factory.mktemp("fmu")
    done = subprocess.run([sys.executable, str(ROOT / "build_fmu.py"), "--out", str(out)],
                          capture_output=True, text=True, cwd=ROOT)
    assert done.returncode == 0, f"build_fmu.py failed:\n{done.stdout}\n{done.stderr}"
    path = Path(done.stdout.strip().splitlines()[-1])
    assert path == out / "ParticleDamper.fmu", f"build printed {path}"
    return path


@pytest.fixture(scope="session")
def fmu(fmu_path):
    """The built FMU extracted once (:class:`damper_fmu.fmi.ExtractedFmu`)."""
    from damper_fmu.fmi import ExtractedFmu

    with ExtractedFmu(fmu_path) as extracted:
        yield extracted
