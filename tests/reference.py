"""Independent reference solutions for the tests (dense direct solves)."""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg


def direct_inertance(structure, frequencies, excite: int, extra_damping=None) -> np.ndarray:
    """-w^2 p_i^T (K - w^2 M + i w C)^-1 p_excite [(m/s2)/N] at every point, (k, points)."""
    C = structure.C0 if extra_damping is None else structure.C0 + extra_damping
    p = structure.force_vector(excite)
    out = np.empty((len(frequencies), structure.points.shape[1]), dtype=complex)
    for i, f in enumerate(frequencies):
        w = 2 * math.pi * f
        x = scipy.linalg.solve(structure.K - w * w * structure.M + 1j * w * C, p)
        out[i] = -w * w * (structure.points.T @ x)
    return out


def condition(structure, frequencies, symbols) -> float:
    """The largest condition number of K + k_m M + s_v C0 over the frequencies."""
    return max(np.linalg.cond(structure.K + k_m * structure.M + s_v * structure.C0)
               for k_m, s_v, _ in (symbols(f) for f in frequencies))
