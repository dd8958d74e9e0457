"""The case: the beam, its holes and powder, damping, excitation, as a TOML file.

:func:`load_case` reads and validates a TOML file once; every field that is
wrong or unknown raises :class:`CaseError` naming the field, its value and
what is allowed. The paper's rig is the default (:data:`DEFAULT_CASE_TOML`).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path

from damper_fmu.model import DamperParameters, ParameterError

__all__ = ["CaseError", "Beam", "Hole", "PointMass", "Case", "load_case", "default_case",
           "case_to_toml", "DEFAULT_CASE_TOML", "MEASUREMENT_POINTS", "POINT_NAMES"]

#: P1..P6 at x = L i / 6 (P6 is the tip).
MEASUREMENT_POINTS = 6
#: Their names, as the result files' columns use them.
POINT_NAMES = tuple(f"P{i}" for i in range(1, MEASUREMENT_POINTS + 1))

DEFAULT_CASE_TOML = """\
# The paper's rig (Lei & Wu, section 3). Lengths m, masses kg, SI throughout.
[beam]
length = 1.0            # clamped at x = 0
width = 0.04
thickness = 0.015       # bending in the thin direction, I = b t^3 / 12
youngs_modulus = 67e9
density = 2750.0
elements = 40           # Euler-Bernoulli Hermite elements

# Holes drilled into the top face; the removed aluminium leaves the beam's
# mass, the loss of bending stiffness is neglected.
[[holes]]
position = 0.92
diameter = 0.010
depth = 0.012

[[holes]]
position = 0.94
diameter = 0.010
depth = 0.012

[[holes]]
position = 0.96
diameter = 0.010
depth = 0.012

[[holes]]
position = 0.98
diameter = 0.010
depth = 0.012

[particles]
set = "tungsten"        # tungsten | steel (see [particle_sets])
packing_ratio = 0.4

# Damper parameters shared by every hole (FMU parameter names).
[damper]
strain_rate_invariant = 100.0
gas_density = 1.204
gravity = 9.81
coefficient_set = 0     # 0 as printed, 1 consistent
amplitude_mode = 0      # 0 envelope, 1 instantaneous
frequency_source = 0    # 0 the host's frequency, 1 estimated by the FMU

[particle_sets.tungsten]
particle_density = 17000.0
particle_diameter = 3e-4
restitution = 0.6
particle_friction = 0.3
wall_friction = 0.2

[particle_sets.steel]
particle_density = 7858.0
particle_diameter = 5e-4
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
coupling = "implicit"   # implicit | explicit
backend = "fmu"         # fmu | inprocess
rho_inf = 0.9           # generalized-alpha high-frequency radius; 1 = Newmark average acceleration

# Point masses (none by default), e.g. a 0.5 kg shaker armature at the tip:
# [[point_masses]]
# position = 1.0
# mass = 0.5
"""


class CaseError(ValueError):
    """A case field that is wrong: names the field, its value and what is allowed."""

    def __init__(self, name: str, value: object, allowed: str):
        self.name, self.value, self.allowed = name, value, allowed
        super().__init__(f"{name} = {value!r}: {allowed}")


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
    position: float
    diameter: float
    depth: float

    @property
    def volume(self) -> float:
        return math.pi * self.diameter ** 2 / 4.0 * self.depth


@dataclass(frozen=True)
class PointMass:
    position: float
    mass: float


@dataclass(frozen=True)
class Case:
    """A validated case. ``damper_parameters(i)`` gives hole i's FMU parameters."""

    beam: Beam
    holes: tuple
    particle_set: str
    packing_ratio: float
    damper: dict
    particle_sets: dict
    zeta: float
    damping_modes: tuple
    force_amplitude: float
    excite_point: int
    step: float
    coupling: str
    backend: str
    rho_inf: float = 0.9
    point_masses: tuple = field(default=())

    def measurement_positions(self) -> list:
        return [self.beam.length * i / MEASUREMENT_POINTS
                for i in range(1, MEASUREMENT_POINTS + 1)]

    def damper_parameters(self, i: int) -> dict:
        """FMU parameters of hole i (a dict of FMU variable names)."""
        hole = self.holes[i]
        params = dict(self.particle_sets[self.particle_set])
        params.update(self.damper)
        params.update(packing_ratio=self.packing_ratio, hole_diameter=hole.diameter,
                      hole_depth=hole.depth)
        return params

    def with_options(self, **changes) -> "Case":
        """A copy with fields changed, validated again."""
        return validate(replace(self, **changes))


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


def _choice(table: dict, key: str, where: str, choices) -> str:
    name = f"{where}.{key}"
    value = table.get(key)
    if value not in choices:
        raise CaseError(name, value, f"one of {', '.join(choices)}")
    return value


def _no_extra(table: dict, where: str, known) -> None:
    if not isinstance(table, dict):
        raise CaseError(where, table, "must be a table")
    for key in table:
        if key not in known:
            raise CaseError(f"{where}.{key}" if where else key, table[key],
                            f"unknown field; allowed: {', '.join(sorted(known))}")


SECTIONS = ("beam", "holes", "particles", "damper", "particle_sets", "damping", "excitation",
            "simulation", "point_masses")
DAMPER_SHARED = ("strain_rate_invariant", "gas_density", "gravity", "coefficient_set",
                 "amplitude_mode", "frequency_source")
SET_FIELDS = ("particle_density", "particle_diameter", "restitution", "particle_friction",
              "wall_friction")


def parse_case(data: dict) -> Case:
    """Build and validate a :class:`Case` from a parsed TOML table."""
    _no_extra(data, "", SECTIONS)
    for section in SECTIONS[:-1]:
        if section not in data:
            raise CaseError(section, None, "missing section")
    b = data["beam"]
    _no_extra(b, "beam", ("length", "width", "thickness", "youngs_modulus", "density",
                          "elements"))
    pos = "> 0"
    beam = Beam(
        length=_real(b, "length", "beam", lambda x: x > 0, pos),
        width=_real(b, "width", "beam", lambda x: x > 0, pos),
        thickness=_real(b, "thickness", "beam", lambda x: x > 0, pos),
        youngs_modulus=_real(b, "youngs_modulus", "beam", lambda x: x > 0, pos),
        density=_real(b, "density", "beam", lambda x: x > 0, pos),
        elements=_int(b, "elements", "beam", lambda n: 1 <= n <= 2000,
                      "an integer from 1 to 2000"),
    )
    if not isinstance(data["holes"], list):
        raise CaseError("holes", data["holes"], "an array of tables [[holes]]")
    holes = []
    for i, h in enumerate(data["holes"]):
        where = f"holes[{i}]"
        _no_extra(h, where, ("position", "diameter", "depth"))
        holes.append(Hole(
            position=_real(h, "position", where, lambda x: 0 < x <= beam.length,
                           f"0 < position <= beam.length = {beam.length}"),
            diameter=_real(h, "diameter", where, lambda x: 0 < x < beam.width,
                           f"0 < diameter < beam.width = {beam.width}"),
            depth=_real(h, "depth", where, lambda x: 0 < x < beam.thickness,
                        f"0 < depth < beam.thickness = {beam.thickness}"),
        ))
    masses = []
    for i, m in enumerate(data.get("point_masses", [])):
        where = f"point_masses[{i}]"
        _no_extra(m, where, ("position", "mass"))
        masses.append(PointMass(
            position=_real(m, "position", where, lambda x: 0 <= x <= beam.length,
                           f"0 <= position <= beam.length = {beam.length}"),
            mass=_real(m, "mass", where, lambda x: x >= 0, ">= 0")))
    sets = data["particle_sets"]
    _no_extra(sets, "particle_sets", sets.keys())
    particle_sets = {}
    for name, table in sets.items():
        _no_extra(table, f"particle_sets.{name}", SET_FIELDS)
        missing = [k for k in SET_FIELDS if k not in table]
        if missing:
            raise CaseError(f"particle_sets.{name}.{missing[0]}", None, "missing")
        particle_sets[name] = {k: table[k] for k in SET_FIELDS}
    p = data["particles"]
    _no_extra(p, "particles", ("set", "packing_ratio"))
    particle_set = _choice(p, "set", "particles", tuple(particle_sets))
    packing = _real(p, "packing_ratio", "particles", lambda x: 0 < x < 1,
                    "0 < packing_ratio < 1")
    d = data["damper"]
    _no_extra(d, "damper", DAMPER_SHARED)
    damper = dict(d)
    dm = data["damping"]
    _no_extra(dm, "damping", ("zeta", "modes"))
    zeta = _real(dm, "zeta", "damping", lambda x: 0 <= x < 1, "0 <= zeta < 1")
    modes = dm.get("modes")
    if not (isinstance(modes, list) and len(modes) == 2
            and all(isinstance(k, int) and not isinstance(k, bool) and k >= 1 for k in modes)
            and modes[0] != modes[1]):
        raise CaseError("damping.modes", modes, "two different mode numbers >= 1, e.g. [1, 4]")
    ex = data["excitation"]
    _no_extra(ex, "excitation", ("amplitude", "point"))
    amplitude = _real(ex, "amplitude", "excitation", lambda x: x > 0, "> 0 [N]")
    point = _int(ex, "point", "excitation", lambda n: 1 <= n <= MEASUREMENT_POINTS,
                 f"a measurement point 1..{MEASUREMENT_POINTS}")
    s = data["simulation"]
    _no_extra(s, "simulation", ("step", "coupling", "backend", "rho_inf"))
    step = _real(s, "step", "simulation", lambda x: 0 < x <= 0.01, "0 < step <= 0.01 [s]")
    coupling = _choice(s, "coupling", "simulation", ("implicit", "explicit"))
    backend = _choice(s, "backend", "simulation", ("fmu", "inprocess"))
    rho_inf = _real(s, "rho_inf", "simulation", lambda x: 0 <= x <= 1, "0 <= rho_inf <= 1") \
        if "rho_inf" in s else 0.9
    case = Case(beam=beam, holes=tuple(holes), particle_set=particle_set,
                packing_ratio=packing, damper=damper, particle_sets=particle_sets, zeta=zeta,
                damping_modes=tuple(modes), force_amplitude=amplitude, excite_point=point,
                step=step, coupling=coupling, backend=backend, rho_inf=rho_inf,
                point_masses=tuple(masses))
    return validate(case)


def validate(case: Case) -> Case:
    """Check what spans fields: damper parameters per hole, hole overlap."""
    for i in range(len(case.holes)):
        try:
            DamperParameters(**case.damper_parameters(i))
        except ParameterError as err:
            source = {"packing_ratio": "particles.packing_ratio",
                      "hole_diameter": f"holes[{i}].diameter",
                      "hole_depth": f"holes[{i}].depth"}.get(err.name)
            if source is None and err.name in DAMPER_SHARED:
                source = f"damper.{err.name}"
            if source is None:
                source = f"particle_sets.{case.particle_set}.{err.name}"
            raise CaseError(source, err.value, err.allowed) from None
        except TypeError as err:
            raise CaseError("damper", case.damper, str(err)) from None
    if not 0 < case.packing_ratio < 1:
        raise CaseError("particles.packing_ratio", case.packing_ratio, "0 < packing_ratio < 1")
    if case.excite_point not in range(1, MEASUREMENT_POINTS + 1):
        raise CaseError("excitation.point", case.excite_point,
                        f"a measurement point 1..{MEASUREMENT_POINTS}")
    if case.coupling not in ("implicit", "explicit"):
        raise CaseError("simulation.coupling", case.coupling, "one of implicit, explicit")
    if case.backend not in ("fmu", "inprocess"):
        raise CaseError("simulation.backend", case.backend, "one of fmu, inprocess")
    if not (math.isfinite(case.step) and 0 < case.step <= 0.01):
        raise CaseError("simulation.step", case.step, "0 < step <= 0.01 [s]")
    return case


def load_case(path: Path | None = None) -> Case:
    """Read and validate a case file; ``None`` gives the embedded default."""
    if path is None:
        return parse_case(tomllib.loads(DEFAULT_CASE_TOML))
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as err:
        raise CaseError("--case", str(path), f"cannot be read ({err.strerror})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise CaseError("--case", str(path), f"not valid TOML: {err}") from None
    return parse_case(data)


def default_case() -> Case:
    return load_case(None)


def case_to_toml(case: Case) -> str:
    """The effective case as TOML (what ``python -m beam_host case`` prints)."""
    import tomli_w

    b = case.beam
    data = {
        "beam": dict(length=b.length, width=b.width, thickness=b.thickness,
                     youngs_modulus=b.youngs_modulus, density=b.density, elements=b.elements),
        "holes": [dict(position=h.position, diameter=h.diameter, depth=h.depth)
                  for h in case.holes],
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
    header = ("# Effective case (python -m beam_host case). Edit and pass with --case FILE.\n"
              "# SI units: m, kg, s, N, Pa.\n")
    return header + tomli_w.dumps(data)
