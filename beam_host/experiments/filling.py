"""How much a DEM table's answer hangs on how the powder was put in (docs/validation.md,
"The filling").

A table's *companion* is a shipped DEM folder (``beam_host/data/dem/**/table.csv``)
made for the same hole, powder, packing and gas
(:data:`damper_fmu.component.table.SETUP_KEYS`) with the other filling
(``settings.filling``: poured or settled), at one of the table's grain sizes.
At a peak (Γ, f) the filling's ratio is c_companion / c_table, both at that one
grain size and at the frequency both ran nearest f (log f), interpolated in
log Γ as the FMU interpolates a table: the table's own runs there come from
its convergence.csv, each at the modulus its row chose.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

from damper_fmu.component import DescribingTable, TableError, read_table, setup_mismatch
from damper_fmu.component.model import DamperParameters

from beam_host.dampers.dem_tables import SHIPPED
from beam_host.experiments.reading import MODEL_NAMES

__all__ = ["FillingCheck", "companion", "filling_check", "filling_sentence", "filling_lines"]


def _filling(table: DescribingTable) -> str:
    return ((table.setup or {}).get("settings") or {}).get("filling", "poured")


def companion(table: DescribingTable, path: Path) -> Path | None:
    """The shipped folder's table.csv with the other filling for ``table`` (read from
    ``path``): the same SETUP_KEYS and a grain size in common; None if none ships.
    A table that cannot be read, or is partial (its dem run unfinished), is
    passed over."""
    found = _companion(table, path)
    return None if found is None else found[0]


def _companion(table: DescribingTable, path: Path) -> tuple | None:
    """(:func:`companion`'s path, its table read), or None."""
    if not table.setup or not table.setup.get("parameters"):
        return None
    mine = DamperParameters(**table.setup["parameters"])
    sizes = set(table.setup.get("grain_diameters") or [])
    for other in sorted(SHIPPED.rglob("table.csv")):
        if other.resolve() == Path(path).resolve():
            continue
        try:
            found = read_table(other)
        except TableError:      # a partial table (its run not finished) is no companion
            continue
        theirs = set((found.setup or {}).get("grain_diameters") or [])
        if (found.setup and _filling(found) != _filling(table) and sizes & theirs
                and setup_mismatch(found, mine) is None):
            return other, found
    return None


def _rows(path: Path) -> list:
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(line for line in f if not line.startswith("#")))


def size_table(path: Path, diameter: float) -> DescribingTable:
    """The table at ``path``'s runs at one grain size ``diameter`` [m] (its
    convergence.csv beside it, each point at its row's modulus), as a table."""
    chosen = {(float(r["frequency"]), float(r["velocity_amplitude"])): float(r["modulus"])
              for r in _rows(path)}
    rows = {}
    for r in _rows(Path(path).parent / "convergence.csv"):
        key = (float(r["frequency"]), float(r["velocity_amplitude"]))
        if (key in chosen and math.isclose(float(r["grain_diameter"]), diameter, rel_tol=1e-9)
                and math.isclose(float(r["modulus"]), chosen[key], rel_tol=1e-9)):
            amplitudes, damping, added = rows.setdefault(key[0], ([], [], []))
            amplitudes.append(key[1])
            damping.append(float(r["damping"]))
            added.append(float(r["added_mass"]))
    order = {f: sorted(range(len(a)), key=a.__getitem__) for f, (a, _, _) in rows.items()}
    return DescribingTable({f: tuple([col[i] for i in order[f]] for col in cols)
                            for f, cols in rows.items()}, f"{path} at {1e3 * diameter:g} mm")


@dataclass(frozen=True)
class FillingCheck:
    """A table and its companion at one grain size.

    table, other : DescribingTable
        The table's and the companion's runs at ``diameter``.
    filling, other_filling : str
        Their fillings ("poured", "settled").
    diameter : float
        The grain size compared [m].
    source : Path
        The companion's table.csv.
    """

    table: DescribingTable
    other: DescribingTable
    filling: str
    other_filling: str
    diameter: float
    source: Path

    def nearest(self, frequency: float) -> float:
        """The frequency of both tables nearest ``frequency`` [Hz] in log f (their
        grids differ: between two of one's frequencies the other's interpolation
        would mix in a mode whose c is orders of magnitude apart)."""
        common = set(self.table.frequencies) & set(self.other.frequencies)
        return min(common, key=lambda f: abs(math.log(f / frequency)))

    def ratio(self, gamma: float, frequency: float, gravity: float = 9.81) -> float | None:
        """c_other / c_table at Γ and the common frequency :meth:`nearest` f [Hz];
        None outside either table's Γ range there, or where c_table is 0."""
        f = self.nearest(frequency)
        v = gamma * gravity / (2.0 * math.pi * f)
        c, _, out = self.table.lookup(v, f)
        c_other, _, out_other = self.other.lookup(v, f)
        if out or out_other or c <= 0.0:
            return None
        return c_other / c


def filling_check(table: DescribingTable, path: Path) -> FillingCheck | None:
    """The DEM table at ``path`` (already read as ``table``) against its companion
    (:func:`companion`), at their largest common grain size; None if none ships,
    the table has no convergence.csv beside it, or it was measured on a shaker
    (it has no filling)."""
    if (table.setup or {}).get("source") == "measured":
        return None
    found = _companion(table, path)
    if found is None or not (Path(path).parent / "convergence.csv").exists():
        return None
    other, theirs = found
    d = max(set(table.setup["grain_diameters"]) & set(theirs.setup["grain_diameters"]))
    return FillingCheck(size_table(path, d), size_table(other, d), _filling(table),
                        _filling(theirs), d, other)


def filling_sentence(rows, check: FillingCheck | None, gravity: float = 9.81) -> str:
    """One sentence on the filling at the DEM table's peaks (the first screen's rows:
    ``mode``, ``point``, ``model``, ``gamma``, ``frequency_loaded``)."""
    if check is None:
        return ("How the powder was put in was not varied for this table: no table with "
                "the other filling ships for this hole, powder and packing "
                "(docs/validation.md, “The filling”, shows how much it matters at packing 0.57).")
    parts = []
    for r in rows:
        if r["model"] != MODEL_NAMES[2]:
            continue
        k = check.ratio(r["gamma"], r["frequency_loaded"], gravity)
        parts.append(f"mode {r['mode']} at {r['point']} (Γ {r['gamma']:.2g}, "
                     f"{check.nearest(r['frequency_loaded']):g} Hz) ×"
                     + ("–" if k is None else f"{k:.2f}"))
    where = f"{check.source.parent.parent.name}/{check.source.parent.name}"
    return (f"How much the filling matters: with the powder {check.other_filling} instead of "
            f"{check.filling}, the DEM's c at these peaks changes by {', '.join(parts)} "
            f"({1e3 * check.diameter:g} mm grains, at the frequency both tables ran nearest "
            f"the peak, `{where}`; – outside either table).")


def filling_lines(rows, table: DescribingTable, check: FillingCheck | None,
                  gravity: float = 9.81) -> list:
    """The report's lines on the filling of the DEM ``table`` at its peaks ``rows``:
    ["", :func:`filling_sentence`], or [] for a table measured on a shaker (it has
    no filling)."""
    if (table.setup or {}).get("source") == "measured":
        return []
    return ["", filling_sentence(rows, check, gravity)]
