"""Euler-Bernoulli cantilever: Hermite cubic elements, consistent mass.

Each node has a deflection w and a rotation; node 0 (x = 0) is clamped and
its two degrees of freedom are removed. Points need not be nodes:
:meth:`BeamModel.attachment` gives the vector p(x) of shape-function values
that reads the deflection (or velocity) at x as p.u and applies a point force
F at x as F p: one vector both ways, so the exchanged power F v is exact.

Closed form for checking (bare beam): f_n = (beta_n L)^2 / (2 pi L^2)
sqrt(E I / (rho A)), beta_n L = 1.8751, 4.6941, 7.8548, 10.9955, 14.1372.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from beam_host.case import Case

__all__ = ["BeamModel", "bare_beam", "build_beam", "euler_bernoulli_frequencies",
           "natural_frequencies", "rayleigh_coefficients", "structural_damping", "BETA_L"]

#: Roots of cos(bL) cosh(bL) = -1, the clamped-free beam (first five).
BETA_L = (1.875104068711961, 4.694091132974175, 7.854757438237613, 10.99554073487547,
          14.13716839104647)


def euler_bernoulli_frequencies(case: Case, count: int = 5) -> list:
    """Closed-form natural frequencies [Hz] of the bare cantilever."""
    b = case.beam
    c = math.sqrt(b.youngs_modulus * b.second_moment / (b.density * b.area))
    roots = list(BETA_L)
    while len(roots) < count:          # asymptotic roots (2n - 1) pi / 2
        roots.append((2 * len(roots) + 1) * math.pi / 2)
    return [r ** 2 / (2 * math.pi * b.length ** 2) * c for r in roots[:count]]


def _element_matrices(EI: float, rhoA: float, le: float) -> tuple:
    l2 = le * le
    k = EI / le ** 3 * np.array([[12, 6 * le, -12, 6 * le],
                                 [6 * le, 4 * l2, -6 * le, 2 * l2],
                                 [-12, -6 * le, 12, -6 * le],
                                 [6 * le, 2 * l2, -6 * le, 4 * l2]])
    m = rhoA * le / 420.0 * np.array([[156, 22 * le, 54, -13 * le],
                                      [22 * le, 4 * l2, 13 * le, -3 * l2],
                                      [54, 13 * le, 156, -22 * le],
                                      [-13 * le, -3 * l2, -22 * le, 4 * l2]])
    return k, m


@dataclass
class BeamModel:
    """Assembled matrices of the clamped beam (free degrees of freedom only).

    Attributes
    ----------
    K, M : ndarray
        Stiffness [N/m] and mass [kg] matrices.
    length : float
        Beam length [m].
    elements : int
    """

    K: np.ndarray
    M: np.ndarray
    length: float
    elements: int

    @property
    def ndof(self) -> int:
        return self.K.shape[0]

    def attachment(self, x: float) -> np.ndarray:
        """p(x): the deflection at x [m along the beam] is p.u; a point force F at x is
        F p."""
        if not 0.0 <= x <= self.length * (1 + 1e-12):
            raise ValueError(f"position x = {x!r} m is outside the beam [0, {self.length}]")
        le = self.length / self.elements
        e = min(int(x / le), self.elements - 1)
        xi = x / le - e
        n = np.array([1 - 3 * xi ** 2 + 2 * xi ** 3, le * (xi - 2 * xi ** 2 + xi ** 3),
                      3 * xi ** 2 - 2 * xi ** 3, le * (-xi ** 2 + xi ** 3)])
        full = np.zeros(self.ndof + 2)
        full[2 * e:2 * e + 4] = n
        return full[2:]

    def remove_hole(self, x: float, diameter: float, depth: float, density: float) -> None:
        """Take a drilled cylinder's material out of the mass matrix: the hole's
        centre ``x``, its ``diameter`` and ``depth`` [m], the beam's ``density``
        [kg/m³].

        The hole (axis through the thickness, centre x) removes, at each
        position x + s of its footprint, a chord of width 2 sqrt(r^2 - s^2)
        and the hole's depth: dM = -density * integral A(s) p p^T ds. With
        s = r sin(theta) the integrand is smooth; Gauss-Legendre on theta,
        rescaled so that exactly density * pi r^2 depth is removed.
        """
        r = diameter / 2.0
        theta, w = np.polynomial.legendre.leggauss(24)
        theta = theta * math.pi / 2.0
        weights = w * np.cos(theta) ** 2
        weights *= density * math.pi * r * r * depth / weights.sum()
        for th, wt in zip(theta, weights):
            p = self.attachment(min(max(x + r * math.sin(th), 0.0), self.length))
            self.M -= wt * np.outer(p, p)

    def add_point_mass(self, x: float, mass: float) -> None:
        """Add (or, with mass < 0, remove) a point mass at x [kg]."""
        p = self.attachment(x)
        self.M += mass * np.outer(p, p)


def bare_beam(case: Case, elements: int | None = None) -> BeamModel:
    """The beam without holes or added masses."""
    b = case.beam
    n = elements or b.elements
    le = b.length / n
    k, m = _element_matrices(b.youngs_modulus * b.second_moment, b.density * b.area, le)
    size = 2 * (n + 1)
    K = np.zeros((size, size))
    M = np.zeros((size, size))
    for e in range(n):
        sl = slice(2 * e, 2 * e + 4)
        K[sl, sl] += k
        M[sl, sl] += m
    return BeamModel(K=K[2:, 2:].copy(), M=M[2:, 2:].copy(), length=b.length, elements=n)


def build_beam(case: Case, configuration: str, particle_masses=None,
               elements: int | None = None) -> BeamModel:
    """The beam in one of three configurations.

    Parameters
    ----------
    configuration : {"bare", "empty", "loaded"}
        bare: no holes; empty: holes drilled (their aluminium removed over
        each hole's footprint, the stiffness loss neglected); loaded: empty plus the powder's mass at
        each hole centre.
    particle_masses : sequence of float
        With "loaded": m_p of each hole [kg], as the damper FMU reports it
        (``particle_mass``).
    """
    if configuration not in ("bare", "empty", "loaded"):
        raise ValueError(f"configuration {configuration!r}: one of bare, empty, loaded")
    beam = bare_beam(case, elements)
    if configuration == "bare":
        return beam
    for pm in case.point_masses:
        beam.add_point_mass(pm.position, pm.mass)
    for hole in case.holes:
        beam.remove_hole(hole.position, hole.diameter, hole.depth, case.beam.density)
    if configuration == "loaded":
        if particle_masses is None or len(particle_masses) != len(case.holes):
            raise ValueError("loaded beam: one particle mass per hole is needed")
        for hole, mp in zip(case.holes, particle_masses):
            beam.add_point_mass(hole.position, float(mp))
    return beam


def natural_frequencies(beam: BeamModel, count: int | None = None) -> tuple:
    """(frequencies [Hz], mass-normalised mode shapes as columns)."""
    w2, modes = scipy.linalg.eigh(beam.K, beam.M)
    n = len(w2) if count is None else count
    return np.sqrt(np.maximum(w2[:n], 0.0)) / (2 * math.pi), modes[:, :n]


def rayleigh_coefficients(f_a: float, f_b: float, zeta: float) -> tuple:
    """(a, b) with C = a M + b K giving damping ratio zeta at f_a and f_b [Hz]."""
    wa, wb = 2 * math.pi * f_a, 2 * math.pi * f_b
    a = 2 * zeta * wa * wb / (wa + wb)
    b = 2 * zeta / (wa + wb)
    return a, b


def structural_damping(case: Case, empty: BeamModel) -> np.ndarray:
    """Rayleigh matrix C0 = a M + b K of the empty beam (holes, no powder).

    a, b give the case's zeta at its two damping modes. The powder's mass is
    not structure: the loaded beam keeps the same C0, the dampers add theirs.
    """
    freqs, _ = natural_frequencies(empty, max(case.damping_modes))
    i, j = case.damping_modes
    a, b = rayleigh_coefficients(freqs[i - 1], freqs[j - 1], case.zeta)
    return a * empty.M + b * empty.K
