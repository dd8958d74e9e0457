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
from typing import NamedTuple

from .parameters import BED_MODELS, PARAMETER_INFO, RANDOM_CLOSE_PACKING, DamperParameters, \
    ParameterError

__all__ = [
    "ParameterError",
    "DamperParameters",
    "PARAMETER_INFO",
    "Coefficients",
    "DampingResult",
    "solid_fraction",
    "bed_height",
    "headspace",
    "model_height",
    "rigid_mass",
    "eta_bed",
    "radial_distribution",
    "mixture_density",
    "janssen_coefficient",
    "janssen_exponent",
    "split_ratio",
    "particle_mass",
    "static_forces",
    "coefficients",
    "evaluate",
    "acceleration_ratio",
    "RANDOM_CLOSE_PACKING",
    "BED_MODELS",
]


#: Bounds of the bed-inertia ratio eta_bed = c / (m_p 2 pi f) (spec section 9): a
#: free mass on any dashpot absorbs at most 1/2; a perfectly plastic bed striking
#: the wall twice a cycle, 4/pi.
ETA_FREE_MASS = 0.5
ETA_PLASTIC_IMPACT = 4.0 / math.pi

#: Below this value of x (eq 20) the closed form of epsilon cancels badly.
_SMALL_X = 1e-3


# ---------------------------------------------------------------------------
# Bulk properties
# ---------------------------------------------------------------------------

def solid_fraction(p: DamperParameters) -> float:
    """The solid volume fraction that eqs 2-13 see: alpha_p (packing_definition 0)
    or the bed's bulk packing phi_b (packing_definition 1)."""
    return p.packing_ratio if p.packing_definition == 0 else p.bulk_packing


def bed_height(p: DamperParameters) -> float:
    """Height h_bed [m] of the powder bed at its bulk packing phi_b (spec section 9):
    min(h, alpha_p h / phi_b) when alpha_p is a solid fraction, alpha_p h when it is
    the fill ratio."""
    if p.packing_definition == 1:
        return p.packing_ratio * p.hole_depth
    return min(p.hole_depth, p.packing_ratio * p.hole_depth / p.bulk_packing)


def headspace(p: DamperParameters) -> float:
    """The free height above the bed, h - h_bed [m]."""
    return p.hole_depth - bed_height(p)


def model_height(p: DamperParameters) -> float:
    """The height the gas-solid model uses for h (eq 7, Janssen's split): the hole's
    depth (packing_definition 0, the paper's reading) or the bed's (1)."""
    return p.hole_depth if p.packing_definition == 0 else bed_height(p)


def radial_distribution(packing_ratio: float) -> float:
    """Radial distribution function g_p of the particle phase (eq 2).

    Parameters
    ----------
    packing_ratio : float
        The solid fraction alpha_p, 0 < alpha_p < 1.
    """
    a = packing_ratio
    return 1.0 / (1.0 - a) + 1.5 * a / (1.0 - a) ** 2 + 0.5 * a * a / (1.0 - a) ** 3


def mixture_density(p: DamperParameters) -> float:
    """Density of the gas-particle mixture rho_m [kg/m3] (eq 4)."""
    a = solid_fraction(p)
    return (1.0 - a) * p.gas_density + a * p.particle_density


def janssen_coefficient(particle_friction: float) -> float:
    """Janssen's stress-redirection coefficient J = 1 - sin(atan(mu_p)) (Jaky).

    Parameters
    ----------
    particle_friction : float
        μ_p [-].
    """
    return 1.0 - math.sin(math.atan(particle_friction))


def janssen_exponent(p: DamperParameters) -> float:
    """x = 4 mu_w J h / D, the exponent of Janssen's solution (eqs 18-20); h is
    :func:`model_height`."""
    return 4.0 * p.wall_friction * janssen_coefficient(p.particle_friction) \
        * model_height(p) / p.hole_diameter


def split_ratio(x: float) -> float:
    """Lateral-to-bottom share epsilon = f_w / f_b (eq 20, erratum E3).

    epsilon = (x - 1 + exp(-x)) / (1 - exp(-x)); below x = 1e-3 its series
    x/2 + x^2/12 - x^4/720 avoids cancellation, and epsilon(0) = 0.

    Parameters
    ----------
    x : float
        The Janssen exponent 4 μ_w J h / D of the bed [-].
    """
    if x < _SMALL_X:
        return x / 2.0 + x * x / 12.0 - x ** 4 / 720.0
    em = math.exp(-x)
    return (x - 1.0 + em) / (1.0 - em)


def particle_mass(p: DamperParameters) -> float:
    """Mass of the powder in the hole [kg]: m_p = alpha_p rho_p pi d^2 h / 4 (eq 21),
    or alpha_p phi_b rho_p pi d^2 h / 4 when alpha_p is the fill ratio."""
    fraction = p.packing_ratio if p.packing_definition == 0 \
        else p.packing_ratio * p.bulk_packing
    return fraction * p.particle_density * math.pi * p.hole_diameter ** 2 * p.hole_depth / 4.0


def rigid_mass(p: DamperParameters) -> float:
    """The mass the host adds rigidly at the hole [kg]: m_p with the paper's model
    (the powder moves with the structure), 0 with the bouncing bed and the table
    (their inertia is inside the damper's force)."""
    return particle_mass(p) if p.bed_model == 0 else 0.0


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
    """K1 (eq 9), K2 (eq 13) and K3 (eq 9) for the chosen coefficient set, at the
    solid fraction of :func:`solid_fraction`."""
    a = solid_fraction(p)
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

    Parameters
    ----------
    frequency : float
        f [Hz].
    """
    k1, k2, k3 = _k_terms(p)
    alpha = k1 / k3                                              # eq 8
    alpha1 = k2 / k3                                             # eq 12
    cbar = (9.0 / 16.0) * math.pi ** 3 * p.hole_diameter ** 2 * model_height(p) \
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
             epsilon: float | None = None, coefficients_at: Coefficients | None = None
             ) -> DampingResult:
    """Equivalent damping of the hole at amplitude V [m/s] and frequency f [Hz]
    (eqs 5-14, 22), the collision and friction parts scaled by ``damping_scale``.

    Parameters
    ----------
    p : DamperParameters
    velocity_amplitude : float
        V >= 0 [m/s], the amplitude seen by the model (spec section 4).
    frequency : float
        f > 0 [Hz].
    epsilon : float, optional
        The split ratio of eq 20, if the caller has it already.
    coefficients_at : Coefficients, optional
        ``coefficients(p, frequency)``, if the caller has it already (a core
        stepping at one frequency keeps it).

    Returns
    -------
    DampingResult
    """
    c = coefficients(p, frequency) if coefficients_at is None else coefficients_at
    v = velocity_amplitude
    sv = math.sqrt(v)
    c_c = c.c1 * sv + c.c2 * v - c.c3 * v * sv                   # eq 5
    c_f = c.c11 * v + c.c21 * v * v - c.c31 * v * v * v          # eq 10
    clamp_c = c_c < 0.0
    clamp_f = c_f < 0.0
    c_c = 0.0 if clamp_c else p.damping_scale * c_c              # E4; kappa (section 9)
    c_f = 0.0 if clamp_f else p.damping_scale * c_f
    c_eq = c_c + c_f                                             # eq 14
    eps = split_ratio(janssen_exponent(p)) if epsilon is None else epsilon
    c_b = c_eq / (1.0 + eps)                                     # eq 22
    c_w = eps * c_eq / (1.0 + eps)
    x_c = math.sqrt(c.alpha * v / frequency)
    x_f = v * math.sqrt(c.alpha1 / frequency)
    valid = x_c <= 1.0 and x_f <= 1.0 and not clamp_c and not clamp_f
    return DampingResult(c_c, c_f, c_eq, c_b, c_w, x_c, x_f, clamp_c, clamp_f, valid)


def acceleration_ratio(amplitude: float, frequency: float, gravity: float) -> float:
    """Γ = V ω / g [1]: the wall's acceleration amplitude over g (below 1 a bed rests).

    Parameters
    ----------
    amplitude : float
        V [m/s].
    frequency : float
        f [Hz].
    gravity : float
        g [m/s²].
    """
    return amplitude * 2.0 * math.pi * frequency / gravity


def eta_bed(damping: float, mass: float, frequency: float) -> float:
    """The bed-inertia ratio eta_bed = c / (m_p 2 pi f) [1] (spec sections 6, 9); 0
    without powder mass.

    Parameters
    ----------
    damping : float
        c [N·s/m].
    mass : float
        m_p [kg].
    frequency : float
        f [Hz].
    """
    return damping / (mass * 2.0 * math.pi * frequency) if mass > 0.0 else 0.0
