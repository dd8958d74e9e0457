"""Without a usable LAMMPS the DEM's tests skip and say why (and the rest of the
tool does not need one): an old LAMMPS first on PATH (Debian 12's of 2022, say)
and the ``[dem]`` extra's ``lmp`` hidden, in a mount namespace of its own."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

import other_pythons

HERE = Path(__file__).resolve().parent
NO_HIDE = other_pythons.can_hide()

#: What ``lmp -h`` of an old LAMMPS with GRANULAR prints (the lines read).
OLD_HELP = """
Large-scale Atomic/Molecular Massively Parallel Simulator - 23 Jun 2022 - Update 1

Installed packages:

GRANULAR KSPACE MANYBODY

"""


def test_with_an_old_lammps_first_on_path_the_dem_tests_skip_saying_why(tmp_path):
    if NO_HIDE:
        pytest.skip(NO_HIDE)
    folder = tmp_path / "bin"
    folder.mkdir()
    fake = folder / "lmp"
    fake.write_text("#!/bin/sh\ncat <<'EOF'\n" + OLD_HELP + "EOF\n")
    fake.chmod(0o755)
    extra = Path(sys.executable).parent / "lmp"            # the [dem] extra's, if any
    # the DEM's tests and one that needs no LAMMPS (the DEM verdict's rule)
    cmd = [sys.executable, "-m", "pytest", "-q", "-rs", "-n", "0", "-p", "no:cacheprovider",
           str(HERE / "test_dem.py"), str(HERE / "test_dem_tables.py"), "-k",
           "not shipped_table and (test_dem.py or reference)"]
    env = dict(os.environ, PATH=f"{folder}{os.pathsep}{os.environ.get('PATH', '')}")
    done = subprocess.run(other_pythons.hidden(cmd, hide=[],
                                               bind_null=[extra] if extra.exists() else []),
                          capture_output=True, text=True, timeout=600, env=env, cwd=HERE.parent)
    out = done.stdout + done.stderr
    assert done.returncode == 0, out[-3000:]
    assert "1 passed, 1 skipped" in out and "failed" not in out, out[-3000:]
    assert "no usable LAMMPS" in out and "too old (23 Jun 2022" in out, \
        f"the skip does not say why: {out[-3000:]}"
    assert "pip install" in out, f"the reason does not say how to install one: {out[-3000:]}"
