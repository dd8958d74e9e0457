"""The DEM describing-function tables the tool ships, and the one that fits a case.

Each table in ``beam_host/data/dem/<name>/table.csv`` was made by
``python -m damper_fmu dem``; its header records the command and the setup
(the damper parameters and the DEM settings). A table fits a case when every
hole's powder and hole (the parameters a DEM point depends on, below) equal
the table's. The DEM settings (coarse grains, modulus) are the table's own.
"""

from __future__ import annotations

import math
from pathlib import Path

__all__ = ["SHIPPED", "POWDER_KEYS", "shipped_tables", "table_setup", "matching_table"]

#: Where the shipped tables are.
SHIPPED = Path(__file__).resolve().parents[1] / "data" / "dem"
#: The damper parameters a DEM point depends on (not the paper model's coefficients).
POWDER_KEYS = ("packing_ratio", "packing_definition", "bulk_packing", "particle_density",
               "particle_diameter", "restitution", "particle_friction", "wall_friction",
               "hole_diameter", "hole_depth", "lid", "gravity")


def shipped_tables() -> list:
    """The shipped tables' paths, sorted."""
    return sorted(SHIPPED.glob("*/table.csv"))


def table_setup(path: Path) -> dict | None:
    """The ``# setup:`` header of a DEM table (parameters and settings), None if
    it has none (a measured table, or one made before the header existed)."""
    from damper_fmu.dem_table import read_done

    return read_done(path)[1]


def _same(a, b) -> bool:
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return math.isclose(float(a), float(b), rel_tol=1e-12, abs_tol=0.0)
    return a == b


def matching_table(case) -> Path | None:
    """The shipped table whose powder and hole equal every hole's of ``case``
    (a :class:`beam_host.case.Case`), None if there is none."""
    from dataclasses import asdict

    holes = [asdict(p) for p in case.dampers]
    for path in shipped_tables():
        setup = table_setup(path)
        if setup is None:
            continue
        params = setup.get("parameters", {})
        if all(_same(hole.get(k), params.get(k)) for hole in holes for k in POWDER_KEYS):
            return path
    return None
