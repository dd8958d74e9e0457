"""Lei & Wu's gas-solid flow model of a powder-filled hole, as pure functions.

Every function takes SI inputs and returns SI outputs. Equation numbers are
those of the paper (Lei & Wu, "Dynamic response prediction of non-obstructive
particle damping using principles of gas-solid flows"), as corrected by the
project's specification (``docs/damper-model.md``, errata E1-E4).

This module uses only the Python standard library: it is shipped inside the
FMU, which must run in an interpreter without numpy or this project.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import NamedTuple

__all__ = [
    "ParameterError",
    "DamperParameters",
    "PARAMETER_INFO",
    "Coefficients",
    "DampingResult",
    "radial_distribution",
    "mixture_density",
    "janssen_coefficient",
    "janssen_exponent",
    "split_ratio",
    "particle_mass",
    "static_forces",
    "coefficients",
    "evaluate",
    "RANDOM_CLOSE_PACKING",
]

#: Packing ratio of randomly close-packed spheres; above it a bed is doubtful.
RANDOM_CLOSE_PACKING = 0.64

#: Below this value of x (eq 20) the closed form of epsilon cancels badly.
_SMALL_X = 1e-3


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


#: Unit, description and allowed range of every parameter (spec section 1).
PARAMETER_INFO = {
    "packing_ratio": _Info(
        "1", "Packing ratio alpha_p: particle volume over hole volume",
        "0 < packing_ratio < 1"),
    "particle_density": _Info(
        "kg/m3", "Particle material density rho_p", "particle_density > 0"),
    "particle_diameter": _Info(
        "m", "Mean particle diameter d_p",
        "0 < particle_diameter < hole_diameter"),
    "restitution": _Info(
        "1", "Particle coefficient of restitution e_p", "0 <= restitution <= 1"),
    "particle_friction": _Info(
        "1", "Particle-particle kinetic friction mu_p (internal friction angle atan(mu_p))",
        "particle_friction >= 0"),
    "wall_friction": _Info(
        "1", "Particle-wall kinetic friction mu_w", "wall_friction >= 0"),
    "strain_rate_invariant": _Info(
        "1/s2", "Second invariant I_2D of the deviatoric strain-rate tensor (calibration)",
        "strain_rate_invariant > 0"),
    "hole_diameter": _Info("m", "Hole (cavity) diameter d = D", "hole_diameter > 0"),
    "hole_depth": _Info("m", "Hole (cavity) depth h", "hole_depth > 0"),
    "gas_density": _Info("kg/m3", "Density of the gas between particles rho_g",
                         "gas_density >= 0"),
    "gravity": _Info("m/s2", "Gravitational acceleration g (static forces only)",
                     "gravity > 0"),
    "coefficient_set": _Info(
        "", "Coefficient set: 0 = as printed in the paper, 1 = consistent reading",
        "coefficient_set in {0, 1}"),
    "amplitude_mode": _Info(
        "", "Velocity amplitude V: 0 = envelope over one period, 1 = instantaneous |v|",
        "amplitude_mode in {0, 1}"),
    "frequency_source": _Info(
        "", "Frequency f: 0 = the frequency input, 1 = estimated from zero crossings",
        "frequency_source in {0, 1}"),
}


def _check_real(name: str, value: object, ok) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(name, value, PARAMETER_INFO[name].allowed + " (a real number)")
    value = float(value)
    if not math.isfinite(value) or not ok(value):
        raise ParameterError(name, value, PARAMETER_INFO[name].allowed)
    return value


def _check_switch(name: str, value: object) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value not in (0, 1):
        raise ParameterError(name, value, PARAMETER_INFO[name].allowed)
    return value


@dataclass(frozen=True)
class DamperParameters:
    """Parameters of one particle-filled hole, validated once on creation.

    All fields are SI (see :data:`PARAMETER_INFO` for units and ranges).
    Defaults are the paper's tungsten powder in a 10 mm x 12 mm hole.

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

    def __post_init__(self):
        checks = {
            "packing_ratio": lambda x: 0.0 < x < 1.0,
            "particle_density": lambda x: x > 0.0,
            "particle_diameter": lambda x: x > 0.0,
            "restitution": lambda x: 0.0 <= x <= 1.0,
            "particle_friction": lambda x: x >= 0.0,
            "wall_friction": lambda x: x >= 0.0,
            "strain_rate_invariant": lambda x: x > 0.0,
            "hole_diameter": lambda x: x > 0.0,
            "hole_depth": lambda x: x > 0.0,
            "gas_density": lambda x: x >= 0.0,
            "gravity": lambda x: x > 0.0,
        }
        for name, ok in checks.items():
            object.__setattr__(self, name, _check_real(name, getattr(self, name), ok))
        for name in ("coefficient_set", "amplitude_mode", "frequency_source"):
            _check_switch(name, getattr(self, name))
        if not self.particle_diameter < self.hole_diameter:
            raise ParameterError(
                "particle_diameter", self.particle_diameter,
                f"0 < particle_diameter < hole_diameter = {self.hole_diameter!r}")

    @classmethod
    def names(cls) -> tuple:
        """The parameter names, in declaration order."""
        return tuple(f.name for f in fields(cls))

    def warnings(self) -> list:
        """Messages for values that are legal but doubtful."""
        out = []
        if self.packing_ratio > RANDOM_CLOSE_PACKING:
            out.append(
                f"packing_ratio = {self.packing_ratio!r} is above random close packing "
                f"({RANDOM_CLOSE_PACKING}); the bed cannot be a loose powder")
        return out


# ---------------------------------------------------------------------------
# Bulk properties
# ---------------------------------------------------------------------------

def radial_distribution(packing_ratio: float) -> float:
    """Radial distribution function g_p of the particle phase (eq 2).

    Parameters
    ----------
    packing_ratio : float
        alpha_p, 0 < alpha_p < 1.
    """
    a = packing_ratio
    return 1.0 / (1.0 - a) + 1.5 * a / (1.0 - a) ** 2 + 0.5 * a * a / (1.0 - a) ** 3


def mixture_density(p: DamperParameters) -> float:
    """Density of the gas-particle mixture rho_m [kg/m3] (eq 4)."""
    return (1.0 - p.packing_ratio) * p.gas_density + p.packing_ratio * p.particle_density


def janssen_coefficient(particle_friction: float) -> float:
    """Janssen's stress-redirection coefficient J = 1 - sin(atan(mu_p)) (Jaky)."""
    return 1.0 - math.sin(math.atan(particle_friction))


def janssen_exponent(p: DamperParameters) -> float:
    """x = 4 mu_w J h / D, the exponent of Janssen's solution (eqs 18-20)."""
    return 4.0 * p.wall_friction * janssen_coefficient(p.particle_friction) \
        * p.hole_depth / p.hole_diameter


def split_ratio(x: float) -> float:
    """Lateral-to-bottom share epsilon = f_w / f_b (eq 20, erratum E3).

    epsilon = (x - 1 + exp(-x)) / (1 - exp(-x)); below x = 1e-3 its series
    x/2 + x^2/12 - x^4/720 avoids cancellation, and epsilon(0) = 0.
    """
    if x < _SMALL_X:
        return x / 2.0 + x * x / 12.0 - x ** 4 / 720.0
    em = math.exp(-x)
    return (x - 1.0 + em) / (1.0 - em)


def particle_mass(p: DamperParameters) -> float:
    """Mass of the powder in the hole m_p = alpha_p rho_p pi d^2 h / 4 [kg] (eq 21)."""
    return p.packing_ratio * p.particle_density * math.pi * p.hole_diameter ** 2 \
        * p.hole_depth / 4.0


def static_forces(p: DamperParameters) -> tuple:
    """Static (gravity) forces on the hole bottom and wall (f_b, f_w) [N].

    f_b = W (1 - exp(-x)) / x (eq 18, -> W as x -> 0) and f_w = W - f_b
    (eq 19, erratum E2), with W the powder's weight.
    """
    weight = particle_mass(p) * p.gravity
    x = janssen_exponent(p)
    if x < _SMALL_X:
        share = 1.0 - x / 2.0 + x * x / 6.0 - x ** 3 / 24.0
    else:
        share = -math.expm1(-x) / x
    f_b = weight * share
    return f_b, weight - f_b


# ---------------------------------------------------------------------------
# Damping coefficients
# ---------------------------------------------------------------------------

class Coefficients(NamedTuple):
    """Series coefficients of eqs 6 and 11 at one frequency.

    c1 [N.s^(1/2)/m^(1/2)], c2 [kg/m], c3, c11 [kg/m], c21, c31: such that
    c_c = c1 V^(1/2) + c2 V - c3 V^(3/2) and c_f = c11 V + c21 V^2 - c31 V^3
    are in N.s/m. ``alpha`` and ``alpha1`` are eqs 8 and 12.
    """

    c1: float
    c2: float
    c3: float
    c11: float
    c21: float
    c31: float
    alpha: float
    alpha1: float


def _k_terms(p: DamperParameters) -> tuple:
    """K1 (eq 9), K2 (eq 13) and K3 (eq 9) for the chosen coefficient set."""
    a = p.packing_ratio
    gp = radial_distribution(a)
    rho_p = p.particle_density
    e = p.restitution
    sin_phi = math.sin(math.atan(p.particle_friction))
    consistent = p.coefficient_set == 1
    # eq 9 prints (1 - e_p); eq 1, from which it follows, has (1 + e_p).
    k1 = 0.2 * math.sqrt(6.0 / math.pi) * ((1.0 + e) if consistent else (1.0 - e)) \
        * a * a * gp * rho_p * p.particle_diameter
    # eq 13 drops the factor 2 of eq 3's collisional term.
    collisional = (2.0 if consistent else 1.0) * rho_p * (1.0 + e) * a * a * gp
    k2 = (a * rho_p + collisional) * sin_phi / (12.0 * math.sqrt(p.strain_rate_invariant))
    k3 = math.pi * p.hole_diameter ** 2 * mixture_density(p)
    return k1, k2, k3


def coefficients(p: DamperParameters, frequency: float) -> Coefficients:
    """Coefficients c1..c3 (eq 6) and c11..c31 (eq 11, erratum E1) at f [Hz].

    With coefficient_set = 1 the third coefficients carry 1 instead of 4
    (eq 4's bracket 3/2 : 3/2 : -3/8).
    """
    k1, k2, k3 = _k_terms(p)
    alpha = k1 / k3                                              # eq 8
    alpha1 = k2 / k3                                             # eq 12
    cbar = (9.0 / 16.0) * math.pi ** 3 * p.hole_diameter ** 2 * p.hole_depth \
        * mixture_density(p)                                     # eq 7
    third = 1.0 if p.coefficient_set == 1 else 4.0
    sf = math.sqrt(frequency)
    return Coefficients(
        c1=4.0 * cbar * math.sqrt(alpha) * sf,
        c2=4.0 * cbar * alpha,
        c3=third * cbar * alpha ** 1.5 / sf,
        c11=4.0 * cbar * math.sqrt(alpha1) * sf,                 # E1: f^(+1/2)
        c21=4.0 * cbar * alpha1,
        c31=third * cbar * alpha1 ** 1.5 / sf,
        alpha=alpha,
        alpha1=alpha1,
    )


class DampingResult(NamedTuple):
    """Equivalent viscous damping of one hole at (V, f), all in N.s/m.

    ``collision`` and ``friction`` are eqs 5 and 10 after clamping at zero
    (E4), ``total`` is eq 14, ``bottom`` and ``lateral`` its Janssen split
    (eq 22). ``series_x_collision``/``series_x_friction`` are the expansion
    parameters of section 6; ``in_validity`` is True where both are <= 1 and
    neither part was clamped.
    """

    collision: float
    friction: float
    total: float
    bottom: float
    lateral: float
    series_x_collision: float
    series_x_friction: float
    collision_clamped: bool
    friction_clamped: bool
    in_validity: bool


def evaluate(p: DamperParameters, velocity_amplitude: float, frequency: float,
             epsilon: float | None = None) -> DampingResult:
    """Equivalent damping of the hole at amplitude V [m/s] and frequency f [Hz].

    Parameters
    ----------
    p : DamperParameters
    velocity_amplitude : float
        V >= 0 [m/s], the amplitude seen by the model (spec section 4).
    frequency : float
        f > 0 [Hz].
    epsilon : float, optional
        The split ratio of eq 20, if the caller has it already.

    Returns
    -------
    DampingResult
    """
    c = coefficients(p, frequency)
    v = velocity_amplitude
    sv = math.sqrt(v)
    c_c = c.c1 * sv + c.c2 * v - c.c3 * v * sv                   # eq 5
    c_f = c.c11 * v + c.c21 * v * v - c.c31 * v * v * v          # eq 10
    clamp_c = c_c < 0.0
    clamp_f = c_f < 0.0
    c_c = 0.0 if clamp_c else c_c                                # E4
    c_f = 0.0 if clamp_f else c_f
    c_eq = c_c + c_f                                             # eq 14
    eps = split_ratio(janssen_exponent(p)) if epsilon is None else epsilon
    c_b = c_eq / (1.0 + eps)                                     # eq 22
    c_w = eps * c_eq / (1.0 + eps)
    x_c = math.sqrt(c.alpha * v / frequency)
    x_f = v * math.sqrt(c.alpha1 / frequency)
    valid = x_c <= 1.0 and x_f <= 1.0 and not clamp_c and not clamp_f
    return DampingResult(c_c, c_f, c_eq, c_b, c_w, x_c, x_f, clamp_c, clamp_f, valid)
