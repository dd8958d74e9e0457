"""The DEM describing-function tables the tool ships, and the one that fits a case.

Each table in ``beam_host/data/dem/<name>/table.csv`` was made by
``python -m damper_fmu dem``; its header records the command and the setup
(the damper parameters and the DEM settings). A table fits a case when every
hole's hole, powder, packing and gas (the parameters a DEM point depends on,
:data:`damper_fmu.component.table.SETUP_KEYS`) equal the table's. The DEM
settings (grain sizes, modulus) are the table's own.
"""

from __future__ import annotations

from pathlib import Path

from damper_fmu.component import read_table, setup_mismatch

__all__ = ["SHIPPED", "shipped_tables", "table_setup", "matching_table"]

#: Where the shipped tables are.
SHIPPED = Path(__file__).resolve().parents[1] / "data" / "dem"


def shipped_tables() -> list:
    """The shipped tables' paths, sorted."""
    return sorted(SHIPPED.glob("*/table.csv"))


def table_setup(path: Path) -> dict | None:
    """The ``# setup:`` header of a DEM table (parameters and settings), None if
    it has none (a measured table, or one made before the header existed)."""
    return read_table(path).setup


def matching_table(case) -> Path | None:
    """The shipped table made for every hole of ``case`` (a
    :class:`beam_host.case.Case`), None if there is none."""
    for path in shipped_tables():
        table = read_table(path)
        if table.setup is None:
            continue
        if all(setup_mismatch(table, p) is None for p in case.dampers):
            return path
    return None
