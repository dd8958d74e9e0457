"""The gas in the hole: the porous piston of a bed that moves relative to its hole
(damper-model.md section 11). Standard library only (it runs inside the FMU).

When the bed lifts off the bottom of a closed hole, the gap that opens under it
fills only with air that flows through the bed; when it falls, the air flows
back. Quasi-static and incompressible, the pressure drop across a bed of height
H moving with velocity u relative to the hole is Ergun's,
ΔP / H = a u + b |u| u, with

    a = 150 μ (1 − ε)² / (ε³ d²)      (viscous, Darcy: a = μ / k)
    b = 1.75 ρ_g (1 − ε) / (ε³ d)      (inertial)

ε = 1 − φ_b the bed's porosity, d the powder's diameter, μ and ρ_g the gas's
viscosity and density. On the bed's cross-section A this is the force

    F_gas = −A H (a u + b |u| u)

on the bed, and its reaction on the hole. It dissipates A H (a u² + b |u|³).
The quasi-static reading holds while the pressure diffuses through the bed fast
against the period: τ = μ H s / (k p₀) ≪ 1/f, with k = μ / a the permeability,
s the free height and p₀ the ambient pressure.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from .model import DamperParameters, bed_height, headspace

__all__ = ["AMBIENT_PRESSURE", "VALIDITY_FRACTION", "GasDrag", "ergun", "drag", "permeability",
           "diffusion_time", "diffusion_ratio", "Segment", "segment", "reach"]

#: The ambient pressure p0 [Pa] of the validity condition.
AMBIENT_PRESSURE = 101325.0
#: The quasi-static reading holds while tau f stays below this (tau ten times shorter
#: than the period).
VALIDITY_FRACTION = 0.1


class GasDrag(NamedTuple):
    """The porous piston's force on a bed moving at u relative to its hole:
    F = −(linear u + quadratic |u| u).

    linear : float
        A H a [N·s/m].
    quadratic : float
        A H b [N·s²/m²].
    """

    linear: float
    quadratic: float

    def force(self, u: float) -> float:
        """F_gas [N] on the bed at relative velocity u [m/s]."""
        return -(self.linear + self.quadratic * abs(u)) * u

    def power(self, u: float) -> float:
        """The power it dissipates [W], A H (a u² + b |u|³) ≥ 0.

        Parameters
        ----------
        u : float
            The bed's velocity relative to the hole [m/s].
        """
        return (self.linear + self.quadratic * abs(u)) * u * u


def ergun(p: DamperParameters) -> tuple:
    """Ergun's coefficients (a [Pa·s/m²], b [kg/m⁴]) of the powder's bed: porosity
    ε = 1 − ``bulk_packing``, diameter ``particle_diameter``."""
    eps = 1.0 - p.bulk_packing
    d = p.particle_diameter
    a = 150.0 * p.gas_viscosity * (1.0 - eps) ** 2 / (eps ** 3 * d * d)
    b = 1.75 * p.gas_density * (1.0 - eps) / (eps ** 3 * d)
    return a, b


def drag(p: DamperParameters) -> GasDrag:
    """The porous piston of ``p``'s bed (zero with ``gas_drag = 0``): A H a and A H b
    with A the hole's cross-section and H the bed's height
    (:func:`damper_fmu.component.model.bed_height`)."""
    if p.gas_drag == 0:
        return GasDrag(0.0, 0.0)
    a, b = ergun(p)
    volume = math.pi * p.hole_diameter ** 2 / 4.0 * bed_height(p)
    return GasDrag(volume * a, volume * b)


def permeability(p: DamperParameters) -> float:
    """The bed's Darcy permeability k = ε³ d² / (150 (1 − ε)²) [m²]."""
    eps = 1.0 - p.bulk_packing
    return eps ** 3 * p.particle_diameter ** 2 / (150.0 * (1.0 - eps) ** 2)


def diffusion_time(p: DamperParameters) -> float:
    """τ = μ H s / (k p₀) [s]: how long the pressure takes to diffuse through the bed
    over the free height s (the headspace; its compressibility sets the time)."""
    return p.gas_viscosity * bed_height(p) * max(headspace(p), 0.0) / (
        permeability(p) * AMBIENT_PRESSURE)


def diffusion_ratio(p: DamperParameters, frequency: float) -> float:
    """τ f: the quasi-static porous piston holds while this stays below
    :data:`VALIDITY_FRACTION`.

    Parameters
    ----------
    frequency : float
        f [Hz].
    """
    return diffusion_time(p) * frequency


# ---------------------------------------------------------------------------
# A bed's flight with the porous piston, in closed form
# ---------------------------------------------------------------------------

class Segment:
    """The relative motion r(τ) (bed minus wall), s(τ) − s₀ under
    dr/dτ = −(A r² + B r + C) from r(0) = r₀: the flight of a bed whose drag is
    A H (a r + b |r| r) on a stretch where r keeps its sign σ (A = σ A H b / m,
    B = A H a / m, C = g + a_w, the effective gravity).

    With y = r + B/(2A) the equation is dy/dτ = D − A y², D = (B² − 4AC)/(4A), whose
    solution y = (y₀ C(τ) + D S(τ)) / M(τ), M = C(τ) + A y₀ S(τ), with C(τ) = cosh λτ,
    S(τ) = sinh(λτ)/λ, λ² = A D = B²/4 − A C, holds for either sign of λ² (cos and
    sin of |λ|τ below zero, τ at zero) and gives s − s₀ = ln M / A − B τ / (2A). With
    A = 0 (no inertial drag) the solution is the linear one, r = r∞ + (r₀ − r∞) e^{−Bτ}.
    """

    __slots__ = ("A", "B", "C", "r0", "_lam2", "_y0", "_D")

    def __init__(self, A: float, B: float, C: float, r0: float):
        self.A, self.B, self.C, self.r0 = A, B, C, r0
        if A != 0.0:
            self._lam2 = 0.25 * B * B - A * C
            self._y0 = r0 + B / (2.0 * A)
            self._D = self._lam2 / A

    def _cs(self, tau: float) -> tuple:
        lam2 = self._lam2
        if lam2 > 0.0:
            lam = math.sqrt(lam2)
            return math.cosh(lam * tau), math.sinh(lam * tau) / lam
        if lam2 < 0.0:
            mu = math.sqrt(-lam2)
            return math.cos(mu * tau), math.sin(mu * tau) / mu
        return 1.0, tau

    def state(self, tau: float) -> tuple:
        """(r, s − s₀) at τ.

        Parameters
        ----------
        tau : float
            Time since the segment's start [s].
        """
        A, B, C, r0 = self.A, self.B, self.C, self.r0
        if A == 0.0:
            if B == 0.0:
                return r0 - C * tau, r0 * tau - 0.5 * C * tau * tau
            r_inf = -C / B
            decay = -math.expm1(-B * tau)              # 1 − e^{−Bτ}
            return r_inf + (r0 - r_inf) * (1.0 - decay), r_inf * tau + (r0 - r_inf) * decay / B
        c, s = self._cs(tau)
        m = c + A * self._y0 * s
        y = (self._y0 * c + self._D * s) / m
        return y - B / (2.0 * A), math.log(m) / A - B * tau / (2.0 * A)

    def zero(self) -> float:
        """The first τ > 0 at which r = 0 (inf if it does not come): where r₀ C(τ) =
        (C + B r₀/2) S(τ), i.e. S/C = q = r₀ / (C + B r₀/2). From r₀ = 0 the bed moves
        away against C and tends to its terminal velocity: r does not return to 0."""
        A, B, C, r0 = self.A, self.B, self.C, self.r0
        if r0 == 0.0:
            return math.inf
        if A == 0.0:
            if B == 0.0:
                t = r0 / C if C != 0.0 else math.inf
            else:
                ratio = B * r0 / C if C != 0.0 else -1.0
                t = math.log1p(ratio) / B if ratio > 0.0 else math.inf
            return t if t > 0.0 else math.inf
        den = C + 0.5 * B * r0
        if den == 0.0:
            return math.inf
        q = r0 / den
        if q <= 0.0:
            return math.inf
        lam2 = self._lam2
        if lam2 > 0.0:
            lam = math.sqrt(lam2)
            return math.atanh(lam * q) / lam if lam * q < 1.0 else math.inf
        if lam2 < 0.0:
            mu = math.sqrt(-lam2)
            return math.atan(mu * q) / mu
        return q


def segment(drag: GasDrag, mass: float, g_e: float, r0: float) -> Segment:
    """The flight from relative velocity ``r0`` under effective gravity ``g_e``
    [m/s²] until r changes sign (at r₀ = 0, the sign it takes: against g_e).

    Parameters
    ----------
    mass : float
        The bed's mass [kg].
    g_e : float
        The effective gravity [m/s²].
    r0 : float
        The starting relative velocity [m/s].
    """
    sign = 1.0 if r0 > 0.0 or (r0 == 0.0 and g_e < 0.0) else -1.0
    return Segment(sign * drag.quadratic / mass, drag.linear / mass, g_e, r0)


def reach(seg: Segment, s0: float, target: float, limit: float) -> float:
    """The τ in [0, ``limit``] at which s = ``target`` on ``seg`` (s is monotone there,
    towards ``target``), to the last bit (bisection safeguarding Newton, s' = r): 0
    if it starts there, inf if s does not reach it by ``limit``.

    Parameters
    ----------
    s0 : float
        The relative position at the segment's start [m].
    target : float
        The position sought [m].
    limit : float
        The longest time searched [s].
    """
    def gap(tau):
        return s0 + seg.state(tau)[1] - target

    g0 = s0 - target
    if g0 == 0.0:            # at the surface and moving into it: contact now
        return 0.0
    g1 = gap(limit)
    if g1 == 0.0:
        return limit
    if (g0 > 0.0) == (g1 > 0.0):
        return math.inf
    lo, hi = 0.0, limit
    tau = 0.5 * limit
    for _ in range(200):
        r, disp = seg.state(tau)
        g = s0 + disp - target
        if g == 0.0:
            return tau
        if (g > 0.0) == (g0 > 0.0):
            lo = tau
        else:
            hi = tau
        step = tau - g / r if r != 0.0 else math.nan
        tau = step if lo < step < hi else 0.5 * (lo + hi)
        if hi - lo <= 4.0 * math.ulp(hi):
            break
    return hi
