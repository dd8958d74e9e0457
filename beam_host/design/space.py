"""What a design may change: the variables of a case file's ``[design]`` table and
their bounds (:class:`DesignSpace`), the target modes, force and mass budget
(:class:`DesignSettings`), the added mass and the checks before a search.

A design sets, within the table's bounds, each hole's packing ratio (``packing``)
or its headspace above the bed (``headspace``, the packing then follows:
α_p = φ_b (1 - s/h)), per hole or one for every hole (``shared = true``); each
hole's depth and diameter (``depth``, ``diameter``; built-in beam only); each
hole's location out of named candidates (``locations``); the powder, out of the
case's particle sets (``powders``). Without a ``[design]`` table every hole's
packing varies in 0.1–0.9.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from damper_fmu.component import headspace, particle_mass

from beam_host.case import Case, read_toml
from beam_host.errors import CaseError, InputError, no_extra
from beam_host.design.optimise import Choice, Real

__all__ = ["DesignSpace", "DesignSettings", "parse_design", "design_space",
           "packing_for_headspace", "added_mass", "lightest_mass", "check_design",
           "overlap", "DEFAULT_PACKING", "SWEEP_POINTS"]

#: Without a [design] table: every hole's packing in this range.
DEFAULT_PACKING = (0.1, 0.9)
#: Frequencies of the harmonic-balance sweep over a mode's window before the
#: peak is refined (the studies use 200; at the default rig's packings 0.1–0.9,
#: under both models, 21 already gives the same refined peaks to 4 digits).
SWEEP_POINTS = 31
KEYS = ("packing", "headspace", "shared", "depth", "diameter", "locations", "powders")


@dataclass(frozen=True)
class DesignSpace:
    """The design variables and their bounds (validated against the case)."""

    holes: int
    packing: tuple | None = None       # (low, high) [-]
    headspace: tuple | None = None     # (low, high) [m]
    shared: bool = False
    depth: tuple | None = None         # (low, high) [m]
    diameter: tuple | None = None      # (low, high) [m]
    locations: tuple | None = None     # candidates: positions [m] or names
    powders: tuple | None = None       # particle-set names

    def _per_hole(self, name: str) -> list:
        return [name] if self.shared else [f"{name}_{i + 1}" for i in range(self.holes)]

    @property
    def variables(self) -> list:
        """The optimiser's variables (:mod:`beam_host.design.optimise`), in pareto.csv's order."""
        out = []
        for name in ("packing", "headspace"):
            bounds = getattr(self, name)
            if bounds is not None:
                out += [Real(n, *bounds) for n in self._per_hole(name)]
        for name in ("depth", "diameter"):
            bounds = getattr(self, name)
            if bounds is not None:
                out += [Real(f"{name}_{i + 1}", *bounds) for i in range(self.holes)]
        if self.locations is not None:
            out += [Choice(f"location_{i + 1}", self.locations) for i in range(self.holes)]
        if self.powders is not None:
            out.append(Choice("powder", self.powders))
        return out

    @property
    def names(self) -> list:
        return [v.name for v in self.variables]

    def _value(self, design: dict, name: str, i: int):
        return design[name] if self.shared else design[f"{name}_{i + 1}"]

    def apply(self, case: Case, design: dict) -> Case:
        """The case with ``design``'s values (raises CaseError where they do not fit)."""
        holes = []
        changes = {}
        if self.powders is not None:
            changes["particle_set"] = design["powder"]
        for i, h in enumerate(case.holes):
            if self.depth is not None:
                h = replace(h, depth=design[f"depth_{i + 1}"])
            if self.diameter is not None:
                h = replace(h, diameter=design[f"diameter_{i + 1}"])
            if self.locations is not None:
                where = design[f"location_{i + 1}"]
                h = replace(h, location=where) if case.imported else replace(h, position=where)
            if self.packing is not None:
                h = replace(h, packing_ratio=self._value(design, "packing", i))
            if self.headspace is not None:
                h = replace(h, packing_ratio=packing_for_headspace(
                    case, self._value(design, "headspace", i), h.depth))
            holes.append(h)
        return case.with_options(holes=tuple(holes), **changes)

    def design_of(self, case: Case) -> dict:
        """The design values that describe ``case`` itself (the reference layout)."""
        out = {}
        for i, h in enumerate(case.holes):
            p = case.dampers[i]
            if self.packing is not None:
                out["packing" if self.shared else f"packing_{i + 1}"] = case.hole_packing(i)
            if self.headspace is not None:
                out["headspace" if self.shared else f"headspace_{i + 1}"] = headspace(p)
            if self.depth is not None:
                out[f"depth_{i + 1}"] = h.depth
            if self.diameter is not None:
                out[f"diameter_{i + 1}"] = h.diameter
            if self.locations is not None:
                out[f"location_{i + 1}"] = h.location if case.imported else h.position
        if self.powders is not None:
            out["powder"] = case.particle_set
        return out

    def to_table(self) -> dict:
        """The space as a [design] table (design.json)."""
        return {k: (list(v) if isinstance(v, tuple) else v)
                for k, v in (("packing", self.packing), ("headspace", self.headspace),
                             ("shared", self.shared), ("depth", self.depth),
                             ("diameter", self.diameter), ("locations", self.locations),
                             ("powders", self.powders)) if v is not None}


@dataclass(frozen=True)
class DesignSettings:
    """What a design is judged by: the target ``modes`` (1-based), the ``force``
    amplitude [N] at the case's excitation point, the ``mass_budget`` [kg] (None:
    no limit), and the sweep points per mode before a peak is refined."""

    modes: tuple = (1,)
    force: float = 1.0
    mass_budget: float | None = None
    sweep_points: int = SWEEP_POINTS


# ---------------------------------------------------------------------------
# The [design] table
# ---------------------------------------------------------------------------

def _bounds(table: dict, key: str, low: float, high: float, allowed: str,
            closed_low: bool = False) -> tuple | None:
    if key not in table:
        return None
    value = table[key]
    name = f"design.{key}"
    if not (isinstance(value, list) and len(value) == 2
            and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                    and math.isfinite(x) for x in value)):
        raise CaseError(name, value, f"[low, high] with {allowed}")
    lo, hi = float(value[0]), float(value[1])
    above = lo >= low if closed_low else lo > low
    if not (above and hi < high and lo < hi):
        raise CaseError(name, value, f"[low, high] with {allowed}")
    return lo, hi


def parse_design(table: dict | None, case: Case) -> DesignSpace:
    """The design space of a ``[design]`` table, checked against ``case``; a bad
    key or bound raises CaseError naming ``design.<key>``, its value and what is
    allowed.

    Parameters
    ----------
    table : dict or None
        The ``[design]`` table (:func:`design_space` reads it from a case file);
        None: every hole's packing in 0.1–0.9 [-].
    case : Case
        The case designed: its holes, beam (for the depth and diameter limits
        [m]) and particle sets.
    """
    n = len(case.holes)
    if not table:
        return DesignSpace(holes=n, packing=DEFAULT_PACKING)
    no_extra(table, "design", KEYS)
    if "packing" in table and "headspace" in table:
        raise CaseError("design.headspace", table["headspace"],
                        "not with design.packing (the headspace sets the packing)")
    shared = table.get("shared", False)
    if not isinstance(shared, bool):
        raise CaseError("design.shared", shared, "true (one packing or headspace for every "
                        "hole) or false (one per hole)")
    packing = _bounds(table, "packing", 0.0, 1.0, "0 < low < high < 1 (the packing ratio)")
    if case.imported and ("depth" in table or "diameter" in table):
        key = "depth" if "depth" in table else "diameter"
        raise CaseError(f"design.{key}", table[key], "not for an imported structure: the "
                        "holes' drilled volume is part of the imported model")
    t, w = case.beam.thickness, case.beam.width
    depth = _bounds(table, "depth", 0.0, t, f"0 < low < high < beam.thickness = {t:g} m")
    diameter = _bounds(table, "diameter", 0.0, w, f"0 < low < high < beam.width = {w:g} m")
    shallowest = depth[0] if depth else min(h.depth for h in case.holes)
    headspace = _bounds(table, "headspace", 0.0, shallowest,
                        f"0 <= low < high < the shallowest hole's depth = {shallowest:g} m",
                        closed_low=True)
    space = DesignSpace(holes=n, packing=packing, headspace=headspace, shared=shared,
                        depth=depth, diameter=diameter,
                        locations=_locations(table, case), powders=_powders(table, case))
    if not space.variables:
        raise CaseError("design", table, f"at least one of {', '.join(KEYS[:2] + KEYS[3:])}")
    return space


def _locations(table: dict, case: Case) -> tuple | None:
    if "locations" not in table:
        return None
    value = table["locations"]
    name, n = "design.locations", len(case.holes)
    if case.imported:
        known = case.structure.location_names
        ok = isinstance(value, list) and all(isinstance(x, str) and x in known for x in value)
        allowed = f"location names of {case.structure.locations_file}"
    else:
        L = case.beam.length
        ok = isinstance(value, list) and all(
            isinstance(x, (int, float)) and not isinstance(x, bool) and 0 < x <= L
            for x in value)
        allowed = f"positions 0 < x <= beam.length = {L:g} m"
    if not ok or len(set(value)) != len(value) or len(value) < n:
        raise CaseError(name, value, f"{n} or more distinct {allowed} (one per hole)")
    return tuple(value if case.imported else (float(x) for x in value))


def _powders(table: dict, case: Case) -> tuple | None:
    if "powders" not in table:
        return None
    value = table["powders"]
    if not (isinstance(value, list) and value and len(set(value)) == len(value)
            and all(isinstance(x, str) and x in case.particle_sets for x in value)):
        raise CaseError("design.powders", value, "distinct particle sets of the case "
                        f"({', '.join(case.particle_sets)})")
    return tuple(value)


def design_space(path) -> dict | None:
    """The ``[design]`` table of a case file (None without a file or a table)."""
    if path is None:
        return None
    return read_toml(path).get("design")


def packing_for_headspace(case: Case, headspace: float, depth: float) -> float:
    """The packing ratio that leaves ``headspace`` [m] above the bed in a hole of
    ``depth`` [m]: the fill 1 - s/h, times φ_b where the packing is a solid
    fraction (damper-model.md section 9)."""
    free = 1.0 - headspace / depth
    return free if case.damper.packing_definition == 1 else case.damper.bulk_packing * free


# ---------------------------------------------------------------------------
# Mass and validity
# ---------------------------------------------------------------------------

def added_mass(case: Case) -> float:
    """Σ m_p [kg], the powder of every hole (eq 21)."""
    return float(sum(particle_mass(p) for p in case.dampers))


def lightest_mass(case: Case, space: DesignSpace) -> float:
    """The lightest added mass [kg] the bounds allow: m_p rises with the packing,
    the depth, the diameter and the density and falls with the headspace, so it
    is each bound's light end and the lightest powder, in every hole."""
    powders = space.powders or (case.particle_set,)
    lightest = min(powders, key=lambda s: case.particle_sets[s]["particle_density"])
    total = 0.0
    for i, h in enumerate(case.holes):
        depth = space.depth[0] if space.depth else h.depth
        d = space.diameter[0] if space.diameter else h.diameter
        packing = space.packing[0] if space.packing else case.hole_packing(i)
        if space.headspace:
            packing = packing_for_headspace(case, space.headspace[1], depth)
        total += particle_mass(replace(case.dampers[i], **case.particle_sets[lightest],
                                       packing_ratio=packing, hole_depth=depth,
                                       hole_diameter=d))
    return total


def check_design(case: Case, space: DesignSpace, settings: DesignSettings) -> None:
    """Refuse, before any work, what cannot be designed: a target mode the case
    has not, a force <= 0, a table (bed_model 2) with anything but locations
    varied, an excitation point that is not a measurement point, a mass budget
    below the lightest design (each an InputError naming it)."""
    modes = settings.modes
    if not modes or any(isinstance(k, bool) or not isinstance(k, int) or k < 1
                        for k in modes) or len(set(modes)) != len(modes):
        raise InputError("modes", ",".join(map(str, modes)), "distinct mode numbers >= 1")
    if max(modes) > 6:
        raise InputError("modes", ",".join(map(str, modes)), "mode numbers 1..6")
    if not (math.isfinite(settings.force) and settings.force > 0):
        raise InputError("force", settings.force, "> 0 [N]")
    if case.bed_model == 2:
        fixed = [k for k in ("packing", "headspace", "depth", "diameter", "powders")
                 if getattr(space, k) is not None]
        if fixed:
            raise InputError("design", ", ".join(fixed), "not with bed_model = 2: a table is "
                             "one hole's describing function at its size, packing and powder; "
                             "vary the locations only ([design] locations = [...])")
    if case.excite_name not in case.point_names:
        raise InputError("excitation.point", case.excite_point, "a measurement point (the "
                         "peaks are read at the excitation point)")
    budget = settings.mass_budget
    if budget is not None:
        lightest = lightest_mass(case, space)
        if not (math.isfinite(budget) and budget >= lightest):
            raise InputError("mass_budget", budget, f">= {lightest:.4g} kg, the lightest "
                             "design the bounds allow")
    if settings.sweep_points < 3:
        raise InputError("sweep_points", settings.sweep_points, ">= 3")


def overlap(case: Case) -> float:
    """How far [m] the beam's holes overlap one another (0 when none do; an
    imported structure's holes need distinct locations: 1 per clash)."""
    if case.imported:
        names = [h.location for h in case.holes]
        return float(len(names) - len(set(names)))
    worst = 0.0
    for i, a in enumerate(case.holes):
        for b in case.holes[i + 1:]:
            worst = max(worst, 0.5 * (a.diameter + b.diameter) - abs(a.position - b.position))
    return worst
