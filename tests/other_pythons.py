"""The other CPython installations of this machine, for the portability tests.

``python tests/other_pythons.py --prepare`` makes, for every other CPython
>= 3.9 with a shared libpython, a virtual environment with fmpy in it (under
``$NOPD_TEST_VENVS``, default ``~/.cache/nopd-damping/test-venvs``); CI runs
it before the suite. Tests that need such an environment skip, naming the
command, where it is missing.

"Other" means an installation other than the one running the tests (the
build installation, ``sys.base_prefix``); :func:`hidden` runs a command with
that installation hidden (``unshare -m`` and a tmpfs over it; root only).
"""

from __future__ import annotations

import glob
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

PROBE = ("import json, sys, sysconfig; v = sysconfig.get_config_var; "
         "print(json.dumps({'version': list(sys.version_info[:2]), "
         "'shared': bool(v('Py_ENABLE_SHARED')), "
         "'lib': (v('LIBDIR') or '') + '/' + (v('INSTSONAME') or ''), "
         "'prefix': sys.base_prefix}))")


def build_installation() -> Path:
    """The installation running the tests (it built the FMU)."""
    return Path(sys.base_prefix).resolve()


def _executables() -> list:
    patterns = [str(Path.home() / ".pyenv/versions/*/bin/python3.*"), "/usr/bin/python3.*",
                "/usr/local/bin/python3.*", "/opt/python*/bin/python3.*"]
    extra = [p for p in os.environ.get("NOPD_TEST_PYTHONS", "").split(os.pathsep) if p]
    found, seen = [], set()
    for path in extra + sorted(set(sum((glob.glob(p) for p in patterns), []))):
        if not os.access(path, os.X_OK) or path.endswith(("-config", "m")) \
                or not Path(path).name.replace("python", "").replace(".", "").isdigit():
            continue
        real = os.path.realpath(path)
        if real not in seen:
            seen.add(real)
            found.append(path)
    return found


def describe(exe: str) -> dict | None:
    """version, shared, lib, prefix of a python executable (None if it does not answer)."""
    try:
        done = subprocess.run([exe, "-I", "-S", "-c", PROBE], capture_output=True, text=True,
                              timeout=30)
        info = json.loads(done.stdout)
    except (OSError, ValueError, subprocess.TimeoutExpired):
        return None
    info["exe"] = exe
    info["name"] = f"{info['version'][0]}.{info['version'][1]}@{info['prefix']}"
    return info


def others() -> list:
    """Every other CPython >= 3.9 with a shared libpython: list of :func:`describe` dicts."""
    build = build_installation()
    out = []
    for exe in _executables():
        info = describe(exe)
        if info and tuple(info["version"]) >= (3, 9) and info["shared"] \
                and Path(info["lib"]).is_file() and Path(info["prefix"]).resolve() != build:
            out.append(info)
    return out


def venv_root() -> Path:
    return Path(os.environ.get("NOPD_TEST_VENVS")
                or Path.home() / ".cache" / "nopd-damping" / "test-venvs")


def venv_python(info: dict) -> Path:
    """Where the fmpy environment of ``info``'s interpreter is (prepared or not)."""
    tag = info["name"].replace("@", "-").replace("/", "_").strip("_")
    return venv_root() / tag / "bin" / "python"


def has_fmpy(python: Path) -> bool:
    if not python.exists():
        return False
    done = subprocess.run([str(python), "-c", "import fmpy, fmpy.fmi2"], capture_output=True)
    return done.returncode == 0


def can_hide() -> str | None:
    """None if :func:`hidden` works here, else why not."""
    if os.geteuid() != 0:
        return "hiding the build installation needs root (unshare -m and a tmpfs)"
    if shutil.which("unshare") is None:
        return "unshare is not installed (util-linux)"
    if str(build_installation()) in ("/", "/usr"):
        return f"the build installation is {build_installation()}: hiding it hides the system"
    done = subprocess.run(["unshare", "-m", "sh", "-c", "mount -t tmpfs tmpfs /mnt"],
                          capture_output=True, text=True)
    if done.returncode != 0:
        return f"unshare -m with a tmpfs does not work here: {done.stderr.strip()}"
    return None


def hidden(cmd: list, hide: list | None = None, bind_null: list | None = None) -> list:
    """``cmd`` wrapped to run with the folders ``hide`` (default: the build
    installation) under empty tmpfs mounts and the files ``bind_null`` covered
    by /dev/null, in a mount namespace of its own."""
    script = "set -e\n"
    for folder in hide if hide is not None else [build_installation()]:
        script += f"mount -t tmpfs tmpfs '{folder}'\n"
    for path in bind_null or []:
        script += f"mount --bind /dev/null '{path}'\n"
    script += 'exec "$@"\n'
    return ["unshare", "-m", "sh", "-c", script, "sh", *map(str, cmd)]


def prepare() -> int:
    """A venv with fmpy for every other CPython (network: the package index)."""
    status = 0
    for info in others():
        python = venv_python(info)
        if has_fmpy(python):
            print(f"{info['name']}: ready ({python})")
            continue
        print(f"{info['name']}: creating {python.parent.parent}", flush=True)
        shutil.rmtree(python.parent.parent, ignore_errors=True)
        steps = [[info["exe"], "-m", "venv", str(python.parent.parent)],
                 [str(python), "-m", "pip", "install", "-q", "fmpy"]]
        for step in steps:
            done = subprocess.run(step, capture_output=True, text=True)
            if done.returncode != 0:
                print(f"{info['name']}: {' '.join(step)} failed:\n{done.stderr[-2000:]}")
                status = 1
                break
    return status


if __name__ == "__main__":
    if sys.argv[1:] == ["--prepare"]:
        sys.exit(prepare())
    for info in others():
        print(info["name"], info["exe"], "fmpy" if has_fmpy(venv_python(info)) else "no fmpy")
