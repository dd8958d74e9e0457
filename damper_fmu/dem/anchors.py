"""Runs of other ``dem`` folders taken into a table: ``dem --anchor FOLDER``
(damper-model.md section 10.2, "Anchors").

An anchor folder holds runs at grain sizes the table did not run, typically a few
points at the powder's own size, which cost hours each. A table row takes them
by two rules:

- an anchor run at the row's own contact modulus is one more grain size of the
  row's extrapolation in x = d/D (:func:`damper_fmu.dem.stats.extrapolate`);
- an anchor run at the powder's own size and another modulus is a check: the
  row's ``coarse_error`` is at least |c_anchor − c_row|. Two coarse sizes cannot
  foresee a change of regime at the real size (the 0.3 mm bed at 415 Hz, Γ 3
  locks into a period-3 motion that the 2.5 and 1.5 mm beds do not show), so
  where the real size was run, its distance from the row is an error the row
  carries.

An anchor must be whole (not ``partial``) and made for the table's hole, powder
and DEM settings; only its grain sizes, moduli and pour modulus (a soft pour,
stiffened in stages: validation.md "Pouring soft") may differ.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from damper_fmu.dem.run import DemError, combine
from damper_fmu.dem.files import as_point, compatible, read_dem_json, unreadable

__all__ = ["Anchors", "read_anchors", "widened"]

#: The setup entries an anchor may differ in from its table (besides its sizes
#: and moduli, which compatible() already allows).
_MAY_DIFFER = ("settings.pour_modulus",)


def _key(f: float, v: float) -> tuple:
    """A point's key, V rounded to 12 digits (a Γ grid's V is recomputed per folder)."""
    return float(f), float(f"{float(v):.12g}")


@dataclass(frozen=True)
class Anchors:
    """The anchor folders' runs, by point.

    folders : tuple of str
        The folders as typed.
    runs : dict
        {(f [Hz], V [m/s] to 12 digits): {(d [m], E [Pa]): [run details, one per pour]}}.
    wall_time : float
        The anchors' run and pour time [s] (the table's ``# cost:``).
    """

    folders: tuple = ()
    runs: dict = field(default_factory=dict)
    wall_time: float = 0.0

    def at(self, f: float, v: float, modulus: float, powder: float) -> tuple:
        """({d: DemPoint} at ``modulus`` [Pa]: more sizes for the row; [DemPoint] at
        the ``powder``'s own size [m] and another modulus: checks) at (f, V)."""
        sizes, checks = {}, []
        for (d, e), runs in sorted(self.runs.get(_key(f, v), {}).items()):
            point = combine([as_point(r) for r in runs])
            if math.isclose(e, modulus, rel_tol=1e-9):
                sizes[d] = point
            elif math.isclose(d, powder, rel_tol=1e-9):
                checks.append(point)
        return sizes, checks


def _read(folder: str) -> dict:
    info = read_dem_json(Path(folder) / "dem.json", "--anchor")
    if info is None:
        raise DemError(f"--anchor {folder!r}: no dem.json there (an anchor is the --out "
                       "folder of a finished dem run)")
    if not isinstance(info.get("runs"), list):
        raise unreadable(Path(folder) / "dem.json", ValueError("no runs"), "--anchor")
    if info.get("partial"):
        raise DemError(f"--anchor {folder!r}: its dem.json is partial ({info.get('points_done')}"
                       f" of {info.get('points')} points); finish that run first")
    return info


def read_anchors(folders, setup: dict, diameters) -> Anchors:
    """The runs of the anchor ``folders`` for a table of ``setup`` (its header's
    setup) and grain sizes ``diameters`` [m]; a folder that is missing, partial,
    made for another hole, powder or settings, that repeats one of the table's
    sizes, or that holds a run another anchor holds too (it would count as a
    second pour) is a DemError naming it."""
    runs, wall, seen, where = {}, 0.0, set(), {}
    for folder in folders or ():
        if folder in seen:
            raise DemError(f"--anchor {folder!r}: given twice")
        seen.add(folder)
        info = _read(folder)
        differ = [k for k in compatible(info.get("setup") or {}, setup) if k not in _MAY_DIFFER]
        if differ:
            raise DemError(f"--anchor {folder!r} was made with other {', '.join(sorted(differ))}"
                           " than this table; an anchor runs the table's hole, powder and "
                           "settings at other grain sizes")
        for r in info["runs"]:
            try:
                d, e = float(r["grain_diameter"]), float(r["modulus"])
            except (KeyError, TypeError, ValueError) as err:
                raise unreadable(Path(folder) / "dem.json", err, "--anchor") from None
            if any(math.isclose(d, x, rel_tol=1e-9) for x in diameters):
                raise DemError(f"--anchor {folder!r}: its grain size {1e3 * d:g} mm is one of "
                               "the table's --grain-diameter; an anchor adds other sizes")
            key = (*_key(r["frequency"], r["velocity_amplitude"]), d, r.get("seed"), e)
            if key in where:
                raise DemError(f"--anchor {folder!r}: its run at {key[0]:g} Hz, V = "
                               f"{key[1]:g} m/s, {1e3 * d:g} mm, E = {e:.3g} Pa is also in "
                               f"--anchor {where[key]!r}; give each run once")
            where[key] = folder
            point = runs.setdefault(_key(r["frequency"], r["velocity_amplitude"]), {})
            point.setdefault((d, e), []).append(r)
            wall += float(r.get("wall_time", 0.0))
        wall += sum(float(b.get("wall_time", 0.0)) for b in info.get("pours", []))
    return Anchors(tuple(folders or ()), runs, wall)


def widened(coarse: float | None, damping: float, checks: list) -> float | None:
    """``coarse`` [N·s/m] at least as large as each check's |c_anchor − c_row| (a row
    without a grain-size error keeps none: one size is not converged)."""
    if coarse is None:
        return None
    return max([coarse] + [abs(q.damping - damping) for q in checks])

