"""The case: the beam, its holes and powder, damping, excitation, as a TOML file.

:func:`load_case` reads a TOML file, merges it over the embedded default
(the paper's rig, :data:`DEFAULT_CASE_TOML`; a file holds only what it
changes) and validates the result once: every field that is wrong or
unknown raises :class:`CaseError` naming the field, its value and what is
allowed.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import asdict, dataclass, field, replace
from functools import cached_property
from pathlib import Path

from damper_fmu.model import PARAMETER_INFO, DamperParameters, ParameterError

from beam_host.errors import CaseError, DataFileError, InputError, no_extra as _no_extra

__all__ = ["InputError", "CaseError", "DataFileError", "Beam", "Hole", "PointMass", "Case", "load_case",
           "default_case", "parse_case", "merge", "case_to_toml", "DEFAULT_CASE_TOML",
           "MEASUREMENT_POINTS", "POINT_NAMES"]

#: P1..P6 at x = L i / 6 (P6 is the tip).
MEASUREMENT_POINTS = 6
#: Their names, as the result files' columns use them.
POINT_NAMES = tuple(f"P{i}" for i in range(1, MEASUREMENT_POINTS + 1))

DEFAULT_CASE_TOML_TEMPLATE = """\
# The paper's rig (Lei & Wu, section 3). Lengths m, masses kg, SI throughout.
[beam]
length = 1.0            # clamped at x = 0
width = 0.04
thickness = 0.015       # bending in the thin direction, I = b t^3 / 12
youngs_modulus = 67e9
density = 2750.0
elements = 40           # Euler-Bernoulli Hermite elements

# Holes drilled into the top face; the removed aluminium leaves the beam's
# mass, the loss of bending stiffness is neglected. A hole may hold its own
# packing_ratio (it then overrides [particles]' for that hole).
[[holes]]
position = 0.92
diameter = {hole_diameter:.3f}
depth = {hole_depth:.3f}

[[holes]]
position = 0.94
diameter = {hole_diameter:.3f}
depth = {hole_depth:.3f}

[[holes]]
position = 0.96
diameter = {hole_diameter:.3f}
depth = {hole_depth:.3f}

[[holes]]
position = 0.98
diameter = {hole_diameter:.3f}
depth = {hole_depth:.3f}

[particles]
set = "tungsten"        # tungsten | steel (see [particle_sets])
packing_ratio = {packing_ratio}

{damper_section}
[particle_sets.tungsten]
{tungsten}

[particle_sets.steel]            # the paper: the diameter "increased from 0.3 mm to 1 mm"
particle_density = 7858.0
particle_diameter = 1e-3
restitution = 0.55
particle_friction = 0.4
wall_friction = 0.35

# Rayleigh damping of the empty beam: zeta at two of its modes.
[damping]
zeta = 0.003
modes = [1, 4]

# Harmonic force F0 sin(2 pi f t) at measurement point P<point>.
[excitation]
amplitude = 1.0
point = 6

[simulation]
step = 1e-4             # communication step [s] of time-domain runs
coupling = "implicit"   # implicit | explicit | monolithic (the reference: backend inprocess)
backend = "fmu"         # fmu | inprocess
rho_inf = 0.9           # generalized-alpha high-frequency radius; 1 = Newmark average acceleration

# Point masses (none by default), e.g. a 0.5 kg shaker armature at the tip:
# [[point_masses]]
# position = 1.0
# mass = 0.5
"""


@dataclass(frozen=True)
class Beam:
    length: float
    width: float
    thickness: float
    youngs_modulus: float
    density: float
    elements: int

    @property
    def area(self) -> float:
        return self.width * self.thickness

    @property
    def second_moment(self) -> float:
        return self.width * self.thickness ** 3 / 12.0


@dataclass(frozen=True)
class Hole:
    """A powder-filled hole: at ``position`` [m] along the built-in beam, or at a
    named ``location`` of an imported structure. ``packing_ratio`` is this hole's
    own packing (``None``: the case's shared ``[particles] packing_ratio``)."""

    position: float | None
    diameter: float
    depth: float
    location: str | None = None
    packing_ratio: float | None = None

    @property
    def volume(self) -> float:
        return math.pi * self.diameter ** 2 / 4.0 * self.depth


@dataclass(frozen=True)
class PointMass:
    position: float
    mass: float


@dataclass(frozen=True)
class Case:
    """A validated case. ``dampers[i]`` is hole i's :class:`DamperParameters`, built
    and checked once by :func:`validate`; ``damper`` is the [damper] table, every
    shared key present (a missing one is the parameter table's default)."""

    beam: Beam
    holes: tuple
    particle_set: str
    packing_ratio: float
    damper: dict
    particle_sets: dict
    zeta: float
    damping_modes: tuple
    force_amplitude: float
    #: 1..6 on the built-in beam, a location name on an imported structure
    excite_point: int | str
    step: float
    coupling: str
    backend: str
    rho_inf: float = 0.9
    point_masses: tuple = field(default=())
    #: None: the built-in beam ([beam]); else the imported structure
    #: (:class:`beam_host.structures.imported.StructureSpec`)
    structure: object = None
    point_names: tuple = POINT_NAMES

    @property
    def imported(self) -> bool:
        return self.structure is not None

    @property
    def excite_name(self) -> str:
        """The excitation point's name (P<n> on the beam)."""
        return self.excite_point if isinstance(self.excite_point, str) \
            else self.point_names[self.excite_point - 1]

    def measurement_positions(self) -> list:
        return [self.beam.length * i / MEASUREMENT_POINTS
                for i in range(1, MEASUREMENT_POINTS + 1)]

    @cached_property
    def dampers(self) -> tuple:
        """Each hole's :class:`DamperParameters`, built once per case (:func:`validate`
        builds and checks them; a copy made by ``dataclasses.replace`` builds its own)."""
        return tuple(DamperParameters(**self._hole_parameters(i))
                     for i in range(len(self.holes)))

    @property
    def bed_model(self) -> int:
        """The bed model of every hole: 0 the paper's dashpot, 1 the bouncing bed, 2 a
        describing-function table."""
        return self.damper["bed_model"]

    def damper_parameters(self, i: int) -> dict:
        """Hole i's FMU parameters, a dict of FMU variable names (``dampers[i]`` as
        the FMU's ``fmi2SetReal``/``SetInteger``/``SetString`` take it)."""
        return asdict(self.dampers[i])

    def _hole_parameters(self, i: int) -> dict:
        """Hole i's FMU parameters from the case's fields (unchecked)."""
        hole = self.holes[i]
        params = dict(self.particle_sets[self.particle_set])
        params.update(self.damper)
        params["table_file"] = params.pop("table", "")       # [damper] table
        params.update(packing_ratio=self.hole_packing(i), hole_diameter=hole.diameter,
                      hole_depth=hole.depth)
        return params

    def point_index(self, point, name: str = "point") -> int:
        """The 1-based index of measurement point ``point`` (its number or its name).

        Raises
        ------
        InputError
            Naming ``name``, when ``point`` is no measurement point of the case.
        """
        names = self.point_names
        if isinstance(point, int) and not isinstance(point, bool) and 1 <= point <= len(names):
            return point
        if isinstance(point, str) and point in names:
            return names.index(point) + 1
        raise InputError(name, point, f"a measurement point 1..{len(names)} or its name "
                         f"({', '.join(names)})")

    def hole_packing(self, i: int) -> float:
        """Hole i's packing ratio [-]: its own, else the shared one."""
        own = self.holes[i].packing_ratio
        return self.packing_ratio if own is None else own

    def with_options(self, **changes) -> "Case":
        """A copy with fields changed, validated again: the one way a case changes.

        The keywords are the Case's field names: ``particle_set`` (the powder's
        name, e.g. ``"steel"``), ``packing_ratio``, ``holes`` (a tuple of
        :class:`Hole`), ``force_amplitude`` [N], ``excite_point``, ``step``
        [s], ``backend``, ``coupling``, ``particle_sets``, ``zeta``, ...
        (docs/api.md lists them), and the [damper] table's keys
        (``bed_model``, ``damping_scale``, ``table``, ...), which change that
        table and every hole's :attr:`dampers`.

        Raises
        ------
        InputError
            Naming a keyword that is neither a field nor a [damper] key, with the
            allowed ones.
        CaseError
            Naming a field whose new value is not allowed.
        """
        from dataclasses import fields

        known = [f.name for f in fields(self)]
        shared = {k: changes.pop(k) for k in list(changes) if k in DAMPER_SHARED}
        for name in changes:
            if name not in known:
                hint = " (the powder is particle_set)" if name in ("particles", "powder") \
                    else ""
                raise InputError(name, changes[name], f"not a Case field{hint}; one of "
                                 f"{', '.join(known)}, or a [damper] key "
                                 f"({', '.join(DAMPER_SHARED)})")
        if shared:
            changes["damper"] = dict(changes.get("damper", self.damper), **shared)
        return validate(replace(self, **changes))

    def describe(self) -> str:
        """One line naming the powder, the holes, the excitation and the numerics."""
        bed = {1: ", bouncing bed", 2: ", table " + Path(self.damper["table"]).name}\
            .get(self.bed_model, "")
        fill = " (fill ratio)" if self.damper["packing_definition"] == 1 else ""
        where = f"{self.structure.kind} structure, " if self.imported else ""
        return (f"{where}{self.particle_set}, packing {self.packing_ratio:g}{fill}{bed}, "
                f"{len(self.holes)} holes, excited at {self.excite_name}, "
                f"{self.backend}/{self.coupling}, h={self.step:g} s")


# ---------------------------------------------------------------------------
# Reading the TOML tables
# ---------------------------------------------------------------------------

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


SECTIONS = ("beam", "holes", "particles", "damper", "particle_sets", "damping", "excitation",
            "simulation", "point_masses", "structure", "measurement", "design")
#: Sections a case may leave out (the rest come from the default); [design] is
#: read by the design command only (beam_host.experiments.design).
OPTIONAL_SECTIONS = ("point_masses", "structure", "measurement", "design")
DAMPER_SHARED = ("strain_rate_invariant", "damping_scale", "gas_density", "gravity",
                 "coefficient_set", "amplitude_mode", "frequency_source", "packing_definition",
                 "bulk_packing", "bed_model", "bed_restitution", "lid", "table")
SET_FIELDS = ("particle_density", "particle_diameter", "restitution", "particle_friction",
              "wall_friction")
#: implicit and explicit couple the dampers step by step; monolithic is the reference
#: (the dampers iterated inside each step, in-process only)
COUPLINGS = ("implicit", "explicit", "monolithic")
#: The packing ratio's range, as the damper's parameter table states it
_PACKING = PARAMETER_INFO["packing_ratio"]
def _toml_value(value) -> str:
    return f'"{value}"' if isinstance(value, str) else repr(value)


def _default_lines(names) -> str:
    """``key = default   # description`` for each of ``names``: the default and the
    words from the damper's parameter table (:data:`damper_fmu.model.PARAMETER_INFO`),
    so that the case file and the FMU's model description state them once."""
    defaults = DamperParameters()
    lines = []
    for name in names:
        field_name = "table_file" if name == "table" else name
        info = PARAMETER_INFO[field_name]
        unit = f" [{info.unit}]" if info.unit not in ("", "1") else ""
        words = ("bed_model 2's describing-function CSV (python -m damper_fmu dem's "
                 "table.csv), relative to this file" if name == "table" else info.description)
        lines.append(f"{name} = {_toml_value(getattr(defaults, field_name))}"
                     f"    # {words}{unit}")
    return "\n".join(lines)


def _default_toml() -> str:
    defaults = DamperParameters()
    damper = ("# Damper parameters shared by every hole (FMU parameter names).\n[damper]\n"
              + _default_lines(DAMPER_SHARED) + "\n")
    return DEFAULT_CASE_TOML_TEMPLATE.format(
        packing_ratio=defaults.packing_ratio, hole_diameter=defaults.hole_diameter,
        hole_depth=defaults.hole_depth, damper_section=damper,
        tungsten=_default_lines(SET_FIELDS))


#: The paper's rig as a case file: the beam and its holes as printed, every damper
#: default generated from :class:`damper_fmu.model.DamperParameters`.
DEFAULT_CASE_TOML = _default_toml()
BACKENDS = ("fmu", "inprocess")
POSITIVE = "> 0"


def _parse_beam(b: dict) -> Beam:
    _no_extra(b, "beam", ("length", "width", "thickness", "youngs_modulus", "density",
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
            _no_extra(h, where, ("location", "diameter", "depth", "packing_ratio"))
            if not isinstance(h.get("location"), str):
                raise CaseError(f"{where}.location", h.get("location"),
                                "a location name of the imported structure (the holes of an "
                                "imported structure name a location, not a position)")
            holes.append(Hole(None, _real(h, "diameter", where, lambda x: x > 0, POSITIVE),
                              _real(h, "depth", where, lambda x: x > 0, POSITIVE),
                              location=h["location"], packing_ratio=own))
            continue
        _no_extra(h, where, ("position", "diameter", "depth", "packing_ratio"))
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
    return _real(h, "packing_ratio", where, _PACKING.ok, _PACKING.allowed)


def _parse_point_masses(items, beam: Beam) -> tuple:
    if not isinstance(items, list):
        raise CaseError("point_masses", items, "an array of tables [[point_masses]]")
    masses = []
    for i, m in enumerate(items):
        where = f"point_masses[{i}]"
        _no_extra(m, where, ("position", "mass"))
        masses.append(PointMass(
            position=_real(m, "position", where, lambda x: 0 <= x <= beam.length,
                           f"0 <= position <= beam.length = {beam.length}"),
            mass=_real(m, "mass", where, lambda x: x >= 0, ">= 0")))
    return tuple(masses)


def _parse_particle_sets(sets: dict) -> dict:
    _no_extra(sets, "particle_sets", sets.keys() if isinstance(sets, dict) else ())
    particle_sets = {}
    for name, table in sets.items():
        _no_extra(table, f"particle_sets.{name}", SET_FIELDS)
        missing = [k for k in SET_FIELDS if k not in table]
        if missing:
            raise CaseError(f"particle_sets.{name}.{missing[0]}", None, "missing")
        particle_sets[name] = {k: table[k] for k in SET_FIELDS}
    return particle_sets


def _parse_damping(dm: dict) -> tuple:
    _no_extra(dm, "damping", ("zeta", "modes"))
    zeta = _real(dm, "zeta", "damping", lambda x: 0 <= x < 1, "0 <= zeta < 1")
    modes = dm.get("modes")
    if not (isinstance(modes, list) and len(modes) == 2
            and all(isinstance(k, int) and not isinstance(k, bool) and k >= 1 for k in modes)
            and modes[0] != modes[1]):
        raise CaseError("damping.modes", modes, "two different mode numbers >= 1, e.g. [1, 4]")
    return zeta, tuple(modes)


def _parse_simulation(s: dict) -> dict:
    _no_extra(s, "simulation", ("step", "coupling", "backend", "rho_inf"))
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
    _no_extra(data, "", SECTIONS)
    for section in SECTIONS:
        if section not in data and section not in OPTIONAL_SECTIONS:
            raise CaseError(section, None, "missing section")
    beam = _parse_beam(data["beam"])
    structure, point_names = _parse_structure(data, Path(base_dir or "."))
    p = data["particles"]
    _no_extra(p, "particles", ("set", "packing_ratio"))
    damper = _shared_damper(data["damper"])
    if "table" in data["damper"]:                   # relative to the case file
        table = damper["table"]
        if not isinstance(table, str):
            raise CaseError("damper.table", table, "a describing-function CSV file's path")
        damper["table"] = str((Path(base_dir or ".") / table).resolve()) if table else ""
    ex = data["excitation"]
    _no_extra(ex, "excitation", ("amplitude", "point"))
    zeta, modes = _parse_damping(data["damping"])
    case = Case(beam=beam, holes=_parse_holes(data["holes"], beam, structure is not None),
                particle_set=p.get("set"),
                packing_ratio=_real(p, "packing_ratio", "particles", _PACKING.ok,
                                    _PACKING.allowed),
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
        _no_extra(table, "structure", ("kind",))
        if "measurement" in data:
            raise CaseError("measurement", data["measurement"], "only with an imported "
                            "structure: the beam's points are P1..P6 at x = L i / 6")
        return None, POINT_NAMES
    from beam_host.structures.imported import parse_structure

    if data.get("point_masses"):
        raise CaseError("point_masses", data["point_masses"], "only with the built-in beam "
                        "(an imported structure holds its masses)")
    m = data.get("measurement")
    _no_extra(m if m is not None else {}, "measurement", ("points",))
    points = (m or {}).get("points")
    if not (isinstance(points, list) and points and all(isinstance(n, str) for n in points)
            and len(set(points)) == len(points)):
        raise CaseError("measurement.points", points, "a list of distinct location names "
                        "(an imported structure's measurement points)")
    return parse_structure(table, base_dir), tuple(points)


def _check_locations(case: Case) -> Case:
    """The excitation point as the beam's index (1..6, or its name P1..P6), or an
    imported structure's location name; every named location exists."""
    ex = case.excite_point
    if not case.imported:
        if isinstance(ex, str) and ex in POINT_NAMES:
            return replace(case, excite_point=POINT_NAMES.index(ex) + 1)
        if isinstance(ex, bool) or not isinstance(ex, int) \
                or ex not in range(1, MEASUREMENT_POINTS + 1):
            raise CaseError("excitation.point", ex, f"a measurement point 1..{MEASUREMENT_POINTS} "
                            f"or its name P1..P{MEASUREMENT_POINTS}")
        return case
    known = case.structure.location_names
    where = case.structure.locations_file

    def check(field_name: str, name) -> None:
        if not isinstance(name, str) or name not in known:
            raise CaseError(field_name, name, f"a location of {where} "
                            f"({', '.join(list(known)[:8])}{', ...' if len(known) > 8 else ''})")

    if isinstance(ex, int) and not isinstance(ex, bool) and 1 <= ex <= len(case.point_names):
        ex = case.point_names[ex - 1]
        case = replace(case, excite_point=ex)
    check("excitation.point", ex)
    for i, name in enumerate(case.point_names):
        check(f"measurement.points[{i}]", name)
    for i, h in enumerate(case.holes):
        check(f"holes[{i}].location", h.location)
    return case


def _damper_field(case: Case, i: int, name: str) -> str:
    """The case field that a hole's damper parameter ``name`` comes from."""
    own = case.holes[i].packing_ratio is not None
    fixed = {"packing_ratio": f"holes[{i}].packing_ratio" if own else "particles.packing_ratio",
             "hole_diameter": f"holes[{i}].diameter",
             "hole_depth": f"holes[{i}].depth"}
    if name in fixed:
        return fixed[name]
    if name == "table_file":
        return "damper.table"
    if name in DAMPER_SHARED:
        return f"damper.{name}"
    return f"particle_sets.{case.particle_set}.{name}"


def _check_table(case: Case) -> None:
    """bed_model 2 needs a readable, well-formed table ([damper] table)."""
    if case.bed_model != 2:
        return
    from damper_fmu.table import TableError, read_table

    table = case.damper["table"]
    if not table:
        raise CaseError("damper.table", table or None, "a describing-function CSV (python -m "
                        "damper_fmu dem's table.csv, or a measured one) for bed_model = 2: "
                        "[damper] table = FILE, or --table FILE")
    try:
        read_table(table)
    except TableError as err:
        raise CaseError("damper.table", table, str(err)) from None


def validate(case: Case) -> Case:
    """The checks of every field that :meth:`Case.with_options` can change, and
    of what spans fields (damper parameters per hole)."""
    if case.particle_set not in case.particle_sets:
        raise CaseError("particles.set", case.particle_set,
                        f"one of {', '.join(case.particle_sets)}")
    if not _PACKING.ok(case.packing_ratio):
        raise CaseError("particles.packing_ratio", case.packing_ratio, _PACKING.allowed)
    for i, h in enumerate(case.holes):
        if h.packing_ratio is not None and not _PACKING.ok(h.packing_ratio):
            raise CaseError(f"holes[{i}].packing_ratio", h.packing_ratio, _PACKING.allowed)
    case = _check_locations(case)
    if case.coupling not in COUPLINGS:
        raise CaseError("simulation.coupling", case.coupling, f"one of {', '.join(COUPLINGS)}")
    if case.backend not in BACKENDS:
        raise CaseError("simulation.backend", case.backend, f"one of {', '.join(BACKENDS)}")
    if case.coupling == "monolithic" and case.backend != "inprocess":
        raise CaseError("simulation.coupling", case.coupling, "implicit or explicit with "
                        f"backend {case.backend!r} (monolithic needs backend 'inprocess')")
    if not (math.isfinite(case.step) and 0 < case.step <= 0.01):
        raise CaseError("simulation.step", case.step, "0 < step <= 0.01 [s]")
    case = replace(case, damper=_shared_damper(case.damper))
    _check_table(case)
    dampers = []
    for i in range(len(case.holes)):
        try:
            dampers.append(DamperParameters(**case._hole_parameters(i)))
        except ParameterError as err:
            raise CaseError(_damper_field(case, i, err.name), err.value, err.allowed) from None
        except TypeError as err:
            raise CaseError("damper", case.damper, str(err)) from None
    case.__dict__["dampers"] = tuple(dampers)       # the cached property, checked
    return case


def _shared_damper(damper: dict) -> dict:
    """The [damper] table with every shared key: a missing one is
    :class:`DamperParameters`' default (the case's ``table`` is its ``table_file``)."""
    if not isinstance(damper, dict):
        raise CaseError("damper", damper, "a table of FMU parameters")
    _no_extra(damper, "damper", DAMPER_SHARED)
    defaults = DamperParameters()
    return {name: damper.get(name, getattr(defaults, "table_file" if name == "table" else name))
            for name in DAMPER_SHARED}


# ---------------------------------------------------------------------------
# Files
# ---------------------------------------------------------------------------

def merge(base: dict, override: dict) -> dict:
    """``override`` over ``base``: tables merge key by key, everything else
    (numbers, strings, arrays such as [[holes]]) replaces."""
    out = dict(base)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merge(out[key], value)
        else:
            out[key] = value
    return out


def read_toml(path: Path) -> dict:
    """A TOML file as a table; a file that cannot be read or parsed is a CaseError."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as err:
        raise CaseError("--case", str(path), f"cannot be read ({err.strerror})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise CaseError("--case", str(path), f"not valid TOML: {err}") from None


def load_case(path: Path | None = None) -> Case:
    """Read and validate a case file merged over the embedded default
    (:data:`DEFAULT_CASE_TOML`): a file needs to hold only what it changes.
    ``None`` gives the default itself.

    Parameters
    ----------
    path : path, optional
        The case file (TOML) [-]; ``None`` gives the embedded default.
    """
    data = tomllib.loads(DEFAULT_CASE_TOML)
    if path is None:
        return parse_case(data)
    return parse_case(merge(data, read_toml(path)), Path(path).resolve().parent)


def default_case() -> Case:
    """The embedded default case, the paper's rig (:data:`DEFAULT_CASE_TOML`): four
    10 × 12 mm holes, tungsten at packing 0.4, 1 N at P6."""
    return load_case(None)


def _hole_table(h: Hole, imported: bool) -> dict:
    where = dict(location=h.location) if imported else dict(position=h.position)
    own = {} if h.packing_ratio is None else dict(packing_ratio=h.packing_ratio)
    return dict(where, diameter=h.diameter, depth=h.depth, **own)


def case_to_toml(case: Case) -> str:
    """The effective case as TOML (what ``python -m beam_host case`` prints)."""
    import tomli_w

    b = case.beam
    data = {
        "beam": dict(length=b.length, width=b.width, thickness=b.thickness,
                     youngs_modulus=b.youngs_modulus, density=b.density, elements=b.elements),
        "holes": [_hole_table(h, case.imported) for h in case.holes],
        "particles": {"set": case.particle_set, "packing_ratio": case.packing_ratio},
        "damper": dict(case.damper),
        "particle_sets": {k: dict(v) for k, v in case.particle_sets.items()},
        "damping": {"zeta": case.zeta, "modes": list(case.damping_modes)},
        "excitation": {"amplitude": case.force_amplitude, "point": case.excite_point},
        "simulation": {"step": case.step, "coupling": case.coupling, "backend": case.backend,
                       "rho_inf": case.rho_inf},
    }
    if case.point_masses:
        data["point_masses"] = [dict(position=m.position, mass=m.mass)
                                for m in case.point_masses]
    if case.imported:
        data["structure"] = case.structure.to_table()      # absolute paths
        data["measurement"] = {"points": list(case.point_names)}
    header = ("# Effective case (python -m beam_host case). Edit and pass with --case FILE;\n"
              "# a file needs to hold only what it changes. SI units: m, kg, s, N, Pa.\n")
    return header + tomli_w.dumps(data)
