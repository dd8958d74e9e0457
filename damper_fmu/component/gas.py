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
           "diffusion_time", "diffusion_ratio"]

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
        """The power it dissipates [W], A H (a u² + b |u|³) ≥ 0."""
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
    :data:`VALIDITY_FRACTION`."""
    return diffusion_time(p) * frequency
