"""The damper's parameters: one table of every parameter's unit, description and
allowed range (:data:`PARAMETER_INFO`, spec sections 1, 9 and 11), and the frozen
:class:`DamperParameters` that checks every field against it once, on creation.

The FMU's start values, min/max and descriptions, the case file's defaults and the
host's checks all come from this table. Standard library only: it ships inside the
FMU.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import NamedTuple

__all__ = ["ParameterError", "DamperParameters", "PARAMETER_INFO", "BED_MODELS",
           "RANDOM_CLOSE_PACKING"]

#: The bed models: 0 the paper's dashpot, 1 the bouncing bed, 2 a describing-function table.
BED_MODELS = (0, 1, 2)
#: Packing ratio of randomly close-packed spheres; above it a bed is doubtful.
RANDOM_CLOSE_PACKING = 0.64


class ParameterError(ValueError):
    """A damper parameter outside its allowed range.

    Attributes
    ----------
    name : str
        The parameter's name (the FMU variable name).
    value : object
        The value that was given.
    allowed : str
        The allowed range, in words.
    """

    def __init__(self, name: str, value: object, allowed: str):
        self.name = name
        self.value = value
        self.allowed = allowed
        super().__init__(f"{name} = {value!r} is not allowed: {allowed}")


class _Info(NamedTuple):
    unit: str
    description: str
    allowed: str
    ok: object                   # value -> bool
    switch: bool = False         # an Integer 0/1 switch (else a Real)
    minimum: float | None = None  # the model description's min / max (inclusive:
    maximum: float | None = None  # FMI has no open bound; ``ok`` is the exact rule)
    string: bool = False         # a String parameter


def _switch(description: str, name: str, values: tuple = (0, 1)) -> _Info:
    return _Info("", description, f"{name} in {{{', '.join(map(str, values))}}}",
                 lambda x: x in values, True, min(values), max(values))


def _real(unit: str, description: str, name: str, lo: float | None = None,
          hi: float | None = None, open_lo: bool = False, open_hi: bool = False,
          allowed: str | None = None) -> _Info:
    """A Real parameter's entry from its bounds, stated once: the words, the check
    and the min/max of the model description all follow from them."""
    if allowed is None:
        lo_op, hi_op = ("<" if open_lo else "<="), ("<" if open_hi else "<=")
        if lo is not None and hi is not None:
            allowed = f"{lo:g} {lo_op} {name} {hi_op} {hi:g}"
        elif lo is not None:
            allowed = f"{name} {'>' if open_lo else '>='} {lo:g}"
        else:
            allowed = f"{name} {hi_op} {hi:g}"

    def ok(x) -> bool:
        return ((lo is None or (x > lo if open_lo else x >= lo))
                and (hi is None or (x < hi if open_hi else x <= hi)))

    return _Info(unit, description, allowed, ok, False, lo, hi)


#: Unit, description, allowed range and check of every parameter (spec sections 1, 9).
PARAMETER_INFO = {
    "packing_ratio": _real(
        "1", "Packing ratio alpha_p: with packing_definition 0 the solid volume over the "
        "hole volume, with 1 the fraction of the hole the bed fills",
        "packing_ratio", 0.0, 1.0, open_lo=True, open_hi=True),
    "particle_density": _real("kg/m3", "Particle material density rho_p", "particle_density",
                              0.0, open_lo=True),
    "particle_diameter": _real(
        "m", "Mean particle diameter d_p", "particle_diameter", 0.0, open_lo=True,
        allowed="0 < particle_diameter < hole_diameter"),
    "restitution": _real("1", "Particle coefficient of restitution e_p", "restitution",
                         0.0, 1.0),
    "particle_friction": _real(
        "1", "Particle-particle kinetic friction mu_p (internal friction angle atan(mu_p))",
        "particle_friction", 0.0),
    "wall_friction": _real("1", "Particle-wall kinetic friction mu_w", "wall_friction", 0.0),
    "strain_rate_invariant": _real(
        "1/s2", "Second invariant I_2D of the deviatoric strain-rate tensor (calibration)",
        "strain_rate_invariant", 0.0, open_lo=True),
    "hole_diameter": _real("m", "Hole (cavity) diameter d = D", "hole_diameter", 0.0,
                           open_lo=True),
    "hole_depth": _real("m", "Hole (cavity) depth h", "hole_depth", 0.0, open_lo=True),
    "gas_density": _real("kg/m3", "Density of the gas between particles rho_g (air at 20 C "
                         "and 1 atm: 1.204; no gas below 100 bar is denser than 100)",
                         "gas_density", 0.0, 100.0),
    "gravity": _real("m/s2", "Gravitational acceleration g along the hole axis", "gravity",
                     0.0, open_lo=True),
    "coefficient_set": _switch(
        "Coefficient set: 0 = as printed in the paper, 1 = consistent reading",
        "coefficient_set"),
    "amplitude_mode": _switch(
        "Velocity amplitude V: 0 = envelope over one period, 1 = instantaneous |v|",
        "amplitude_mode"),
    "frequency_source": _switch(
        "Frequency f: 0 = the frequency input, 1 = estimated from zero crossings",
        "frequency_source"),
    "damping_scale": _real(
        "1", "Damping scale kappa: multiplies the collision and friction damping "
        "(calibration)", "damping_scale", 0.0, 100.0, open_lo=True),
    "packing_definition": _switch(
        "Packing ratio reading: 0 = solid volume fraction of the hole, 1 = fill ratio of a "
        "bed at bulk_packing", "packing_definition"),
    "bulk_packing": _real("1", "Solid fraction phi_b inside the powder bed", "bulk_packing",
                          0.3, 0.74),
    "bed_model": _switch(
        "Bed model: 0 = the paper's dashpot c_eq, 1 = a rigid bed under gravity that rests, "
        "flies and strikes the bottom or the lid, 2 = a describing-function table (DEM or "
        "measured)", "bed_model", BED_MODELS),
    "bed_restitution": _real(
        "1", "Restitution e_b of the bed against the bottom or the lid (bed_model 1)",
        "bed_restitution", 0.0, 1.0, open_hi=True),
    "lid": _switch("Lid: 1 = the hole is closed at its depth h, 0 = open top", "lid"),
    "table_file": _Info("", "The describing-function table of bed_model 2 (CSV: frequency, "
                        "velocity_amplitude, damping, added_mass); empty: the table embedded "
                        "in the FMU", "a file path, or empty", lambda x: isinstance(x, str),
                        string=True),
    "gas_drag": _switch(
        "Gas in the hole (bed_model 1): 1 = the Darcy-Ergun drag of the air flowing through "
        "a bed moving relative to the hole (a porous piston), 0 = a dry bed", "gas_drag"),
    "particle_modulus": _real(
        "Pa", "Young's modulus E_p of the grains' material (tungsten about 4.1e11, steel "
        "2.1e11): the DEM's contacts converge to it (bed_model 2)", "particle_modulus",
        1e6, 2e12),
    "particle_poisson": _real("1", "Poisson's ratio nu_p of the grains' material",
                              "particle_poisson", 0.0, 0.5, open_hi=True),
    "gas_viscosity": _real("Pa.s", "Dynamic viscosity mu of the gas in the hole (air at 20 C: "
                           "1.81e-5; gases lie within 0.8e-5..7e-5 up to 1000 K)",
                           "gas_viscosity", 0.0, 1e-4),
}


def _check(name: str, value: object):
    info = PARAMETER_INFO[name]
    if info.string:
        if not isinstance(value, str):
            raise ParameterError(name, value, info.allowed + " (a string)")
        return value
    if info.switch:
        if isinstance(value, bool) or not isinstance(value, int) or not info.ok(value):
            raise ParameterError(name, value, info.allowed)
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(name, value, info.allowed + " (a real number)")
    value = float(value)
    if not math.isfinite(value) or not info.ok(value):
        raise ParameterError(name, value, info.allowed)
    return value


@dataclass(frozen=True)
class DamperParameters:
    """Parameters of one particle-filled hole, validated once on creation.

    All fields are SI (:data:`PARAMETER_INFO` has each one's allowed range).
    Defaults are the paper's tungsten powder in a 10 mm x 12 mm hole, with
    the paper's model (``bed_model = 0``) and its reading of the packing
    ratio (``packing_definition = 0``).

    Attributes
    ----------
    packing_ratio : float
        α_p: the solid volume over the hole's (packing_definition 0), or the
        fraction of the hole the bed fills (1) [-].
    particle_density : float
        ρ_p, the grains' material [kg/m³].
    particle_diameter : float
        d_p [m].
    restitution, particle_friction, wall_friction : float
        e_p, μ_p and μ_w [-].
    strain_rate_invariant : float
        I_2D, the deviatoric strain-rate invariant (calibration) [1/s²].
    hole_diameter, hole_depth : float
        D and h [m].
    gas_density : float
        ρ_g [kg/m³].
    gravity : float
        g along the hole's axis [m/s²].
    coefficient_set, amplitude_mode, frequency_source, packing_definition : int
        Switches (0/1, :data:`PARAMETER_INFO`) [-].
    damping_scale : float
        κ, the calibration's factor on the collision and friction damping [-].
    bulk_packing : float
        φ_b, the bed's solid fraction [-].
    bed_model : int
        0 the paper's dashpot, 1 the bouncing bed, 2 a table [-].
    bed_restitution : float
        e_b of the bed against the bottom or the lid [-].
    lid, gas_drag : int
        Switches (0/1) [-].
    table_file : str
        bed_model 2's table ("" : the embedded one).
    gas_viscosity : float
        μ of the gas [Pa·s].
    particle_modulus : float
        E_p, the grains' Young's modulus (the DEM's contacts converge to it) [Pa].
    particle_poisson : float
        ν_p [-].

    Raises
    ------
    ParameterError
        If any field is outside its allowed range; the message names the
        field, its value and the range.
    """

    packing_ratio: float = 0.4
    particle_density: float = 17000.0
    particle_diameter: float = 3e-4
    restitution: float = 0.6
    particle_friction: float = 0.3
    wall_friction: float = 0.2
    strain_rate_invariant: float = 100.0
    hole_diameter: float = 0.010
    hole_depth: float = 0.012
    gas_density: float = 1.204
    gravity: float = 9.81
    coefficient_set: int = 0
    amplitude_mode: int = 0
    frequency_source: int = 0
    damping_scale: float = 1.0
    packing_definition: int = 0
    bulk_packing: float = 0.6
    bed_model: int = 0
    bed_restitution: float = 0.0
    lid: int = 1
    table_file: str = ""
    gas_drag: int = 1
    gas_viscosity: float = 1.81e-5
    particle_modulus: float = 4.1e11
    particle_poisson: float = 0.28

    def __post_init__(self):
        for name in PARAMETER_INFO:
            object.__setattr__(self, name, _check(name, getattr(self, name)))
        if not self.particle_diameter < self.hole_diameter:
            raise ParameterError(
                "particle_diameter", self.particle_diameter,
                f"0 < particle_diameter < hole_diameter = {self.hole_diameter!r}")

    @classmethod
    def names(cls) -> tuple:
        """The parameter names, in declaration order."""
        return tuple(f.name for f in fields(cls))

    @classmethod
    def switches(cls) -> tuple:
        """The Integer parameters (switches)."""
        return tuple(n for n, info in PARAMETER_INFO.items() if info.switch)

    @classmethod
    def strings(cls) -> tuple:
        """The String parameters."""
        return tuple(n for n, info in PARAMETER_INFO.items() if info.string)

    def warnings(self) -> list:
        """Messages for values that are legal but doubtful."""
        out = []
        if self.packing_definition == 0 and self.packing_ratio > RANDOM_CLOSE_PACKING:
            out.append(
                f"packing_ratio = {self.packing_ratio!r} is above random close packing "
                f"({RANDOM_CLOSE_PACKING}); the bed cannot be a loose powder")
        if self.packing_definition == 1 and self.bulk_packing > RANDOM_CLOSE_PACKING:
            out.append(
                f"bulk_packing = {self.bulk_packing!r} is above random close packing "
                f"({RANDOM_CLOSE_PACKING}); the bed cannot be a loose powder")
        return out
