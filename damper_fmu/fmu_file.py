"""Where the built FMU lives, and building it on first use."""

from __future__ import annotations

import hashlib
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_FMU = ROOT / "dist" / "ParticleDamper.fmu"


@dataclass(frozen=True)
class FmuBlob:
    """The FMU as bytes, for jobs on other machines; :meth:`path` writes it once."""

    data: bytes
    name: str = "ParticleDamper.fmu"

    @classmethod
    def from_path(cls, path) -> "FmuBlob":
        path = Path(path)
        return cls(path.read_bytes(), path.name)

    def path(self) -> Path:
        digest = hashlib.sha256(self.data).hexdigest()[:16]
        target = Path(tempfile.gettempdir()) / f"nopd-fmu-{digest}" / self.name
        if not target.is_file():
            from .results import atomic_path

            with atomic_path(target) as tmp:      # workers on one machine may race here
                tmp.write_bytes(self.data)
        return target


def ensure_fmu(path=None) -> Path:
    """The FMU at ``path`` (or of an :class:`FmuBlob`); the default one
    (``dist/``) is built if missing.

    Raises
    ------
    FileNotFoundError
        If a path given by the user does not exist.
    RuntimeError
        If the default FMU cannot be built.
    """
    if isinstance(path, FmuBlob):
        return path.path()
    if path is not None:
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"--fmu {path}: no such file")
        return path
    if not DEFAULT_FMU.is_file():
        sys.path.insert(0, str(ROOT))
        try:
            import build_fmu
        finally:
            sys.path.remove(str(ROOT))
        print(f"building {DEFAULT_FMU} (first use)", file=sys.stderr)
        try:
            build_fmu.build(DEFAULT_FMU.parent)
        except build_fmu.BuildError as err:
            raise RuntimeError(f"cannot build the FMU: {err}") from err
    return DEFAULT_FMU
