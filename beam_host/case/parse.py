"""Reading a case's TOML tables into a :class:`beam_host.case.model.Case`.

:func:`parse_case` takes a complete table (the default merged with a user's
file, :func:`beam_host.case.files.load_case`) and builds every field, refusing
an unknown or malformed one with a :class:`beam_host.errors.CaseError` naming its
dotted path, its value and what is allowed; then :func:`beam_host.case.model.validate`
checks what spans fields.
"""

from __future__ import annotations

import math
from pathlib import Path

from beam_host.case.imported import parse_structure
from beam_host.case.model import PACKING, POINT_NAMES, SET_FIELDS, SET_OPTIONAL, Beam, Case, Hole, \
    PointMass, shared_settings, validate
from beam_host.errors import CaseError, no_extra

__all__ = ["parse_case", "SECTIONS", "OPTIONAL_SECTIONS"]

SECTIONS = ("beam", "holes", "particles", "damper", "particle_sets", "damping", "excitation",
            "simulation", "point_masses", "structure", "measurement", "design")
#: Sections a case may leave out (the rest come from the default); [design] is
#: read by the design command only (beam_host.design.search).
OPTIONAL_SECTIONS = ("point_masses", "structure", "measurement", "design")
POSITIVE = "> 0"


def _real(table: dict, key: str, where: str, ok, allowed: str) -> float:
    name = f"{where}.{key}"
    if key not in table:
        raise CaseError(name, None, f"missing; {allowed}")
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value) or not ok(float(value)):
        raise CaseError(name, value, allowed)
    return float(value)


def _int(table: dict, key: str, where: str, ok, allowed: str) -> int:
    name = f"{where}.{key}"
    if key not in table:
        raise CaseError(name, None, f"missing; {allowed}")
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, int) or not ok(value):
        raise CaseError(name, value, allowed)
    return value


def _parse_beam(b: dict) -> Beam:
    no_extra(b, "beam", ("length", "width", "thickness", "youngs_modulus", "density",
                          "elements"))
    positive = {key: _real(b, key, "beam", lambda x: x > 0, POSITIVE)
                for key in ("length", "width", "thickness", "youngs_modulus", "density")}
    elements = _int(b, "elements", "beam", lambda n: 1 <= n <= 2000,
                    "an integer from 1 to 2000")
    return Beam(elements=elements, **positive)


def _parse_holes(items, beam: Beam, imported: bool = False) -> tuple:
    if not isinstance(items, list):
        raise CaseError("holes", items, "an array of tables [[holes]]")
    holes = []
    for i, h in enumerate(items):
        where = f"holes[{i}]"
        own = _hole_packing(h, where)
        if imported:
            no_extra(h, where, ("location", "diameter", "depth", "packing_ratio"))
            if not isinstance(h.get("location"), str):
                raise CaseError(f"{where}.location", h.get("location"),
                                "a location name of the imported structure (the holes of an "
                                "imported structure name a location, not a position)")
            holes.append(Hole(None, _real(h, "diameter", where, lambda x: x > 0, POSITIVE),
                              _real(h, "depth", where, lambda x: x > 0, POSITIVE),
                              location=h["location"], packing_ratio=own))
            continue
        no_extra(h, where, ("position", "diameter", "depth", "packing_ratio"))
        holes.append(Hole(
            position=_real(h, "position", where, lambda x: 0 < x <= beam.length,
                           f"0 < position <= beam.length = {beam.length}"),
            diameter=_real(h, "diameter", where, lambda x: 0 < x < beam.width,
                           f"0 < diameter < beam.width = {beam.width}"),
            depth=_real(h, "depth", where, lambda x: 0 < x < beam.thickness,
                        f"0 < depth < beam.thickness = {beam.thickness}"),
            packing_ratio=own))
    return tuple(holes)


def _hole_packing(h, where: str) -> float | None:
    """A hole's own packing_ratio (optional; it overrides [particles]' for that hole)."""
    if not isinstance(h, dict) or "packing_ratio" not in h:
        return None
    return _real(h, "packing_ratio", where, PACKING.ok, PACKING.allowed)


def _parse_point_masses(items, beam: Beam) -> tuple:
    if not isinstance(items, list):
        raise CaseError("point_masses", items, "an array of tables [[point_masses]]")
    masses = []
    for i, m in enumerate(items):
        where = f"point_masses[{i}]"
        no_extra(m, where, ("position", "mass"))
        masses.append(PointMass(
            position=_real(m, "position", where, lambda x: 0 <= x <= beam.length,
                           f"0 <= position <= beam.length = {beam.length}"),
            mass=_real(m, "mass", where, lambda x: x >= 0, ">= 0")))
    return tuple(masses)


def _parse_particle_sets(sets: dict) -> dict:
    no_extra(sets, "particle_sets", sets.keys() if isinstance(sets, dict) else ())
    particle_sets = {}
    for name, table in sets.items():
        no_extra(table, f"particle_sets.{name}", SET_FIELDS + SET_OPTIONAL)
        missing = [k for k in SET_FIELDS if k not in table]
        if missing:
            raise CaseError(f"particle_sets.{name}.{missing[0]}", None, "missing")
        particle_sets[name] = {k: table[k] for k in SET_FIELDS + SET_OPTIONAL if k in table}
    return particle_sets


def _parse_damping(dm: dict) -> tuple:
    no_extra(dm, "damping", ("zeta", "modes"))
    zeta = _real(dm, "zeta", "damping", lambda x: 0 <= x < 1, "0 <= zeta < 1")
    modes = dm.get("modes")
    if not (isinstance(modes, list) and len(modes) == 2
            and all(isinstance(k, int) and not isinstance(k, bool) and k >= 1 for k in modes)
            and modes[0] != modes[1]):
        raise CaseError("damping.modes", modes, "two different mode numbers >= 1, e.g. [1, 4]")
    return zeta, tuple(modes)


def _parse_simulation(s: dict) -> dict:
    no_extra(s, "simulation", ("step", "coupling", "backend", "rho_inf"))
    out = {"coupling": s.get("coupling"), "backend": s.get("backend"),
           "step": _real(s, "step", "simulation", lambda x: x > 0, "0 < step <= 0.01 [s]")}
    if "rho_inf" in s:
        out["rho_inf"] = _real(s, "rho_inf", "simulation", lambda x: 0 <= x <= 1,
                               "0 <= rho_inf <= 1")
    return out


def parse_case(data: dict, base_dir: Path | None = None) -> Case:
    """Build and validate a :class:`Case` from a complete parsed TOML table
    (:func:`load_case` merges a partial file over the default first); the
    files an imported [structure] names are relative to ``base_dir`` (the case
    file's folder; default the working directory)."""
    no_extra(data, "", SECTIONS)
    for section in SECTIONS:
        if section not in data and section not in OPTIONAL_SECTIONS:
            raise CaseError(section, None, "missing section")
    beam = _parse_beam(data["beam"])
    structure, point_names = _parse_structure(data, Path(base_dir or "."))
    p = data["particles"]
    no_extra(p, "particles", ("set", "packing_ratio"))
    table = dict(data["damper"]) if isinstance(data["damper"], dict) else data["damper"]
    if not isinstance(table, dict):
        raise CaseError("damper", table, "a table of FMU parameters")
    if table.get("table"):                          # relative to the case file
        if not isinstance(table["table"], str):
            raise CaseError("damper.table", table["table"], "a describing-function CSV file's "
                            "path")
        table["table"] = str((Path(base_dir or ".") / table["table"]).resolve())
    damper = shared_settings(table)
    ex = data["excitation"]
    no_extra(ex, "excitation", ("amplitude", "point"))
    zeta, modes = _parse_damping(data["damping"])
    case = Case(beam=beam, holes=_parse_holes(data["holes"], beam, structure is not None),
                particle_set=p.get("set"),
                packing_ratio=_real(p, "packing_ratio", "particles", PACKING.ok,
                                    PACKING.allowed),
                damper=damper,
                particle_sets=_parse_particle_sets(data["particle_sets"]), zeta=zeta,
                damping_modes=modes,
                force_amplitude=_real(ex, "amplitude", "excitation", lambda x: x > 0,
                                      "> 0 [N]"),
                excite_point=ex.get("point"),
                point_masses=_parse_point_masses(data.get("point_masses", []), beam),
                structure=structure, point_names=point_names,
                **_parse_simulation(data["simulation"]))
    return validate(case)


def _parse_structure(data: dict, base_dir: Path) -> tuple:
    """(structure spec or None, measurement point names) from [structure] and
    [measurement]."""
    table = data.get("structure", {"kind": "beam"})
    if not isinstance(table, dict):
        raise CaseError("structure", table, "a table")
    if table.get("kind", "beam") == "beam":
        no_extra(table, "structure", ("kind",))
        if "measurement" in data:
            raise CaseError("measurement", data["measurement"], "only with an imported "
                            "structure: the beam's points are P1..P6 at x = L i / 6")
        return None, POINT_NAMES
    if data.get("point_masses"):
        raise CaseError("point_masses", data["point_masses"], "only with the built-in beam "
                        "(an imported structure holds its masses)")
    m = data.get("measurement")
    no_extra(m if m is not None else {}, "measurement", ("points",))
    points = (m or {}).get("points")
    if not (isinstance(points, list) and points and all(isinstance(n, str) for n in points)
            and len(set(points)) == len(points)):
        raise CaseError("measurement.points", points, "a list of distinct location names "
                        "(an imported structure's measurement points)")
    return parse_structure(table, base_dir), tuple(points)
