"""Where the built FMU lives, checking a given one, and building it on first use.

In a checkout (an editable install) the default FMU is ``dist/ParticleDamper.fmu``
of the checkout; installed without ``-e`` it is in a per-user cache,
``$XDG_CACHE_HOME/nopd-damping/<version>/`` (default ``~/.cache/...``),
never in site-packages. Standard library only.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree

from damper_fmu import __version__
from damper_fmu.packaging.build import BUILD_ID_FILE, BuildError, build, build_id
from damper_fmu.tools.results import atomic_path

__all__ = ["FmuError", "FMU_NAME", "checkout_root", "default_fmu_path", "check_fmu",
           "locate_fmu", "ensure_fmu", "FmuBlob"]

FMU_NAME = "ParticleDamper.fmu"


class FmuError(RuntimeError):
    """An FMU that cannot be built or read, or an FMI call that failed; says which and why."""


def checkout_root() -> Path | None:
    """The source checkout this package runs from (editable install), or None."""
    root = Path(__file__).resolve().parents[2]
    if (root / "pyproject.toml").is_file() and (root / "damper_fmu").is_dir():
        return root
    return None


def default_fmu_path() -> Path:
    """``dist/ParticleDamper.fmu`` of the checkout, else the per-user cache's."""
    root = checkout_root()
    if root is not None:
        return root / "dist" / FMU_NAME
    cache = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return cache / "nopd-damping" / __version__ / FMU_NAME


def _platform_binary() -> tuple | None:
    """(binaries folder, library suffix) of this platform in FMI 2.0 (None where
    FMI 2.0 names none)."""
    import platform
    import sys

    system = {"linux": ("linux", ".so"), "win32": ("win", ".dll"),
              "darwin": ("darwin", ".dylib")}.get(sys.platform)
    if system is None or platform.machine().lower() not in ("x86_64", "amd64", "i386",
                                                             "i686", "x86", "arm64"):
        return None
    return f"{system[0]}{64 if sys.maxsize > 2 ** 32 else 32}", system[1]


def check_fmu(path, option: str = "--fmu") -> Path:
    """``path`` if it is a readable FMU that this machine can run: a file, a zip
    archive with a modelDescription.xml of FMI 2.0 co-simulation and a binary
    for this platform; else :class:`FmuError` naming ``option``, the file and
    why."""
    path = Path(path)
    if not path.exists():
        raise FmuError(f"{option} {path}: no such file")
    if path.is_dir():
        raise FmuError(f"{option} {path}: a folder, not an FMU file (name the .fmu file)")
    if not path.is_file():
        raise FmuError(f"{option} {path}: not a regular file (an FMU is a .fmu zip archive)")
    try:
        with zipfile.ZipFile(path) as zf:
            root = ElementTree.fromstring(zf.read("modelDescription.xml"))
            names = set(zf.namelist())
    except zipfile.BadZipFile:
        raise FmuError(f"{option} {path}: not an FMU (not a zip archive)") from None
    except KeyError:
        raise FmuError(f"{option} {path}: not an FMU (no modelDescription.xml)") from None
    except (ElementTree.ParseError, OSError) as err:
        raise FmuError(f"{option} {path}: not a valid FMU ({err})") from None
    cs = root.find("CoSimulation")
    if root.get("fmiVersion") != "2.0" or cs is None:
        raise FmuError(f"{option} {path}: not an FMI 2.0 co-simulation FMU "
                       f"(fmiVersion {root.get('fmiVersion')!r})")
    platform_binary = _platform_binary()
    if platform_binary is not None:
        folder, suffix = platform_binary
        binary = f"binaries/{folder}/{cs.get('modelIdentifier', '')}{suffix}"
        if binary not in names:
            have = sorted({n.split("/")[1] for n in names
                           if n.startswith("binaries/") and n.count("/") >= 2})
            raise FmuError(f"{option} {path}: no binary for this platform ({binary}; the "
                           f"FMU has {', '.join(have) if have else 'no binaries'})")
    return path


def built_from(path) -> str | None:
    """The build id recorded in an FMU (None if it has none or is unreadable)."""
    try:
        with zipfile.ZipFile(path) as zf:
            return zf.read(BUILD_ID_FILE).decode().strip()
    except (OSError, KeyError, zipfile.BadZipFile):
        return None


def locate_fmu(path=None) -> Path:
    """The FMU at ``path`` (checked), of an :class:`FmuBlob`, or the default one;
    never builds (library calls use this: the FMU is built by ``python -m
    damper_fmu build`` or by a command's first use, :func:`ensure_fmu`).

    Raises
    ------
    FmuError
        If a given file is not an FMU, or the default one is missing or was
        built from other sources than these.
    """
    if isinstance(path, FmuBlob):
        return path.path()
    if path is not None:
        return check_fmu(path)
    target = default_fmu_path()
    if not target.is_file():
        raise FmuError(f"the damper FMU is not built ({target}): run python -m damper_fmu "
                       "build, or give the FMU's path")
    if built_from(target) != build_id():
        raise FmuError(f"the damper FMU {target} was built from other sources than these: run "
                       "python -m damper_fmu build again, or give the FMU's path")
    return target


def ensure_fmu(path=None) -> Path:
    """The FMU at ``path`` (checked), of an :class:`FmuBlob`, or the default one,
    built when it is missing or was built from other sources than these: the
    command line's explicit first-use step (library calls use :func:`locate_fmu`).

    Raises
    ------
    FmuError
        If a given file is not an FMU, or the default FMU cannot be built.
    """
    if isinstance(path, FmuBlob):
        return path.path()
    if path is not None:
        return check_fmu(path)
    import sys

    target = default_fmu_path()
    if not target.is_file() or built_from(target) != build_id():
        why = "first use" if not target.is_file() else "its sources changed"
        print(f"building {target} ({why})", file=sys.stderr)
        try:
            build(target.parent)
        except BuildError as err:
            raise FmuError(f"cannot build the FMU: {err}") from None
    return target


@dataclass(frozen=True)
class FmuBlob:
    """The FMU as bytes, for jobs on other machines; :meth:`path` writes it once."""

    data: bytes
    name: str = FMU_NAME

    @classmethod
    def from_path(cls, path) -> "FmuBlob":
        path = Path(path)
        return cls(path.read_bytes(), path.name)

    def path(self) -> Path:
        digest = hashlib.sha256(self.data).hexdigest()[:16]
        target = Path(tempfile.gettempdir()) / f"nopd-fmu-{digest}" / self.name
        if not target.is_file():
            with atomic_path(target) as tmp:      # workers on one machine may race here
                tmp.write_bytes(self.data)
        return target
