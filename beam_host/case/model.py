"""The case as typed objects (the beam, the holes, point masses, the case itself) and
its rules (:func:`validate`, the checks of every field and of what spans fields).

A :class:`Case` holds each field once. The powder's damper settings shared by
every hole (the case file's [damper] table) are one typed
:class:`damper_fmu.component.DamperParameters`, ``damper``; each hole's own
parameters, :attr:`Case.dampers`, follow from it, the powder set, the hole's
size and its packing, and are checked once, by :func:`validate`. Every range is
the damper's parameter table's (:data:`damper_fmu.component.PARAMETER_INFO`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, replace
from functools import cached_property
from pathlib import Path

from damper_fmu.component import PARAMETER_INFO, DamperParameters, ParameterError, TableError, \
    read_table, setup_mismatch

from beam_host.errors import CaseError, InputError, no_extra

__all__ = ["Beam", "Hole", "PointMass", "Case", "validate", "shared_settings",
           "MEASUREMENT_POINTS", "POINT_NAMES", "BACKENDS", "COUPLINGS", "DAMPER_SHARED",
           "SET_FIELDS", "SET_OPTIONAL", "PACKING"]

#: P1..P6 at x = L i / 6 (P6 is the tip).
MEASUREMENT_POINTS = 6
#: Their names, as the result files' columns use them.
POINT_NAMES = tuple(f"P{i}" for i in range(1, MEASUREMENT_POINTS + 1))
#: The damper backends: the FMU through fmpy, or the damper's cores in process.
BACKENDS = ("fmu", "inprocess")
#: implicit and explicit couple the dampers step by step; monolithic is the reference
#: (the dampers iterated inside each step, in-process only)
COUPLINGS = ("implicit", "explicit", "monolithic")
#: The [damper] table's keys: damper parameters every hole shares ("table" is the
#: parameter table_file).
DAMPER_SHARED = ("strain_rate_invariant", "damping_scale", "gas_density", "gravity",
                 "coefficient_set", "amplitude_mode", "frequency_source", "packing_definition",
                 "bulk_packing", "bed_model", "bed_restitution", "lid", "table", "gas_drag",
                 "gas_viscosity")
#: The packing ratio's range, as the damper's parameter table states it.
PACKING = PARAMETER_INFO["packing_ratio"]
#: A powder set's keys ([particle_sets.NAME]).
SET_FIELDS = ("particle_density", "particle_diameter", "restitution", "particle_friction",
              "wall_friction")
#: ... and the keys a set may leave out (the material's elasticity: the DEM's contacts;
#: a set without them takes the damper's defaults, tungsten's).
SET_OPTIONAL = ("particle_modulus", "particle_poisson")


def parameter_name(key: str) -> str:
    """The damper parameter a [damper] key sets."""
    return "table_file" if key == "table" else key


def shared_settings(table: dict, base: DamperParameters | None = None) -> DamperParameters:
    """The [damper] keys of ``table`` over ``base`` (default: the parameters'
    defaults), checked: a bad value is a CaseError naming ``damper.<key>``."""
    no_extra(table, "damper", DAMPER_SHARED)
    try:
        return replace(base or DamperParameters(),
                       **{parameter_name(k): v for k, v in table.items()})
    except ParameterError as err:
        key = "table" if err.name == "table_file" else err.name
        raise CaseError(f"damper.{key}", err.value, err.allowed) from None


@dataclass(frozen=True)
class Beam:
    """The built-in cantilever (the case's ``[beam]``).

    Attributes
    ----------
    length, width, thickness : float
        L, b and t [m].
    youngs_modulus : float
        E [Pa].
    density : float
        ρ [kg/m³].
    elements : int
        Euler–Bernoulli elements [-].
    """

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
    own packing (``None``: the case's shared ``[particles] packing_ratio``).

    Attributes
    ----------
    position : float or None
        Along the built-in beam [m].
    diameter, depth : float
        D and h [m].
    location : str or None
        The imported structure's location.
    packing_ratio : float or None
        This hole's α_p [-].
    """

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
    """A rigid point mass on the built-in beam (``[[point_masses]]``).

    Attributes
    ----------
    position : float
        Along the beam [m].
    mass : float
        [kg].
    """

    position: float
    mass: float


@dataclass(frozen=True)
class Case:
    """A validated case. ``damper`` is the [damper] table, every hole's shared damper
    settings; ``dampers[i]`` is hole i's :class:`DamperParameters`, built from it and
    checked once by :func:`beam_host.case.model.validate`.

    Attributes
    ----------
    packing_ratio : float
        The shared α_p [-].
    zeta : float
        The empty structure's Rayleigh damping ratio at ``damping_modes`` [-].
    force_amplitude : float
        The excitation's F0 [N].
    step : float
        The communication step H [s].
    rho_inf : float
        Generalized-α's high-frequency spectral radius [-].
    """

    beam: Beam
    holes: tuple
    particle_set: str
    packing_ratio: float
    damper: DamperParameters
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
    #: (:class:`beam_host.case.imported.StructureSpec`)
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
        return tuple(self.hole_damper(i) for i in range(len(self.holes)))

    def hole_damper(self, i: int) -> DamperParameters:
        """Hole i's parameters: the shared settings, the powder set, the hole's size and
        packing (ParameterError if one is not allowed)."""
        hole = self.holes[i]
        return replace(self.damper, **self.particle_sets[self.particle_set],
                       packing_ratio=self.hole_packing(i), hole_diameter=hole.diameter,
                       hole_depth=hole.depth)

    @property
    def bed_model(self) -> int:
        """The bed model of every hole: 0 the paper's dashpot, 1 the bouncing bed, 2 a
        describing-function table."""
        return self.damper.bed_model

    def damper_parameters(self, i: int) -> dict:
        """Hole i's FMU parameters, a dict of FMU variable names (``dampers[i]`` as
        the FMU's ``fmi2SetReal``/``SetInteger``/``SetString`` take it)."""
        return asdict(self.dampers[i])

    def uff_node(self, name: str) -> tuple:
        """(node, direction) of a location in UFF terms (direction 1..3 = +X..+Z):
        the built-in beam's P<k> is node k along +Z (its bending direction); an
        imported structure's location its node and direction in the file, or,
        for a modal CSV or matrices, its 1-based row in the locations' file, +Z."""
        if self.structure is None:
            return self.point_names.index(name) + 1, 3
        return self.structure.uff_node(name)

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
            changes["damper"] = shared_settings(shared, changes.get("damper", self.damper))
        return validate(replace(self, **changes))

    def describe(self) -> str:
        """One line naming the powder, the holes, the excitation and the numerics."""
        bed = {1: ", bouncing bed", 2: ", table " + Path(self.damper.table_file).name}\
            .get(self.bed_model, "")
        fill = " (fill ratio)" if self.damper.packing_definition == 1 else ""
        where = f"{self.structure.kind} structure, " if self.imported else ""
        return (f"{where}{self.particle_set}, packing {self.packing_ratio:g}{fill}{bed}, "
                f"{len(self.holes)} holes, excited at {self.excite_name}, "
                f"{self.backend}/{self.coupling}, h={self.step:g} s")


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


def _check_table(case: Case, dampers: tuple) -> None:
    """bed_model 2 needs a readable, well-formed table ([damper] table), made for
    every hole's hole, powder, packing and gas (one line naming the field and both
    values otherwise; a table without a setup header is accepted)."""
    if case.bed_model != 2:
        return
    path = case.damper.table_file
    if not path:
        raise CaseError("damper.table", None, "a describing-function CSV (python -m "
                        "damper_fmu dem's table.csv, or a measured one) for bed_model = 2: "
                        "[damper] table = FILE, or --table FILE")
    try:
        table = read_table(path)
    except TableError as err:
        raise CaseError("damper.table", path, str(err)) from None
    for i, p in enumerate(dampers):
        wrong = setup_mismatch(table, p)
        if wrong is not None:
            name, made_for, here = wrong
            raise CaseError(_damper_field(case, i, name), here, f"the table {path} was made "
                            f"for {name} = {made_for!r} (a table is one hole's: make one for "
                            "this hole with python -m damper_fmu dem)")


def validate(case: Case) -> Case:
    """The checks of every field that :meth:`Case.with_options` can change, and
    of what spans fields (damper parameters per hole)."""
    if case.particle_set not in case.particle_sets:
        raise CaseError("particles.set", case.particle_set,
                        f"one of {', '.join(case.particle_sets)}")
    if not case.holes and not PACKING.ok(case.packing_ratio):    # else each hole's checks it
        raise CaseError("particles.packing_ratio", case.packing_ratio, PACKING.allowed)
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
    if not isinstance(case.damper, DamperParameters):
        raise CaseError("damper", case.damper, "the shared damper settings (a "
                        "DamperParameters; a dict goes through shared_settings)")
    dampers = []
    for i in range(len(case.holes)):
        try:
            dampers.append(case.hole_damper(i))
        except ParameterError as err:
            raise CaseError(_damper_field(case, i, err.name), err.value, err.allowed) from None
    _check_table(case, tuple(dampers))
    case.__dict__["dampers"] = tuple(dampers)       # the cached property, checked
    return case
