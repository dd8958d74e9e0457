"""Where the built FMU lives, and building it on first use."""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_FMU = ROOT / "dist" / "ParticleDamper.fmu"


def ensure_fmu(path: Path | None = None) -> Path:
    """The FMU at ``path``; the default one (``dist/``) is built if missing.

    Raises
    ------
    FileNotFoundError
        If a path given by the user does not exist.
    RuntimeError
        If the default FMU cannot be built.
    """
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
