"""The host structure of one configuration: matrices and attachment vectors.

A :class:`Structure` is what the co-simulation master, harmonic balance and
the experiments work on: the mass, stiffness and structural damping
matrices (M, K, C0) in the structure's coordinates, and one attachment
vector per hole and per measurement point. An attachment vector p reads a
velocity at its location (p . v) and applies a point force there (F p): one
vector both ways, so the power the structure and a damper exchange is the
same number on both sides.

:func:`assemble` builds it for the built-in beam (``beam_host.beam``): the
loaded configuration carries the masses that the dampers report as rigidly
attached (``particle_mass`` of each hole).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from .beam import build_beam, structural_damping
from .case import POINT_NAMES, Case

__all__ = ["Structure", "assemble", "CONFIGURATIONS"]

CONFIGURATIONS = ("bare", "empty", "loaded")


@dataclass
class Structure:
    """M a + C0 v + K u = F, with named attachment points.

    Attributes
    ----------
    M, K, C0 : ndarray (n, n)
        Mass [kg], stiffness [N/m] and structural (Rayleigh) damping [N.s/m].
    holes : ndarray (n, holes)
        Attachment vectors at the hole centres, one column per hole.
    points : ndarray (n, points)
        Attachment vectors at the measurement points, one column each.
    point_names : tuple of str
        The measurement points' names, the result files' column names.
    """

    M: np.ndarray
    K: np.ndarray
    C0: np.ndarray
    holes: np.ndarray
    points: np.ndarray
    point_names: tuple = POINT_NAMES

    @property
    def ndof(self) -> int:
        return self.K.shape[0]

    def force_vector(self, point: int) -> np.ndarray:
        """Unit point force at measurement point ``point`` (1-based)."""
        return self.points[:, point - 1].copy()

    def energy(self, u, v) -> float:
        """Kinetic + strain energy [J]."""
        return 0.5 * float(v @ self.M @ v) + 0.5 * float(u @ self.K @ u)

    def natural_frequencies(self, count: int | None = None) -> tuple:
        """(frequencies [Hz], mass-normalised mode shapes as columns) of (M, K)."""
        w2, modes = scipy.linalg.eigh(self.K, self.M)
        n = len(w2) if count is None else count
        return np.sqrt(np.maximum(w2[:n], 0.0)) / (2 * math.pi), modes[:, :n]


def assemble(case: Case, configuration: str, masses=None) -> Structure:
    """The built-in beam in ``configuration`` ("bare", "empty" or "loaded").

    ``masses`` [kg], one per hole, are added rigidly at the hole centres of
    the loaded beam. The structural damping is the empty beam's in every
    configuration (the powder is not structure).
    """
    if configuration not in CONFIGURATIONS:
        raise ValueError(f"configuration {configuration!r}: one of {', '.join(CONFIGURATIONS)}")
    empty = build_beam(case, "empty")
    beam = build_beam(case, configuration, masses)
    C0 = structural_damping(case, empty)
    holes = np.column_stack([beam.attachment(h.position) for h in case.holes]) \
        if case.holes else np.zeros((beam.ndof, 0))
    points = np.column_stack([beam.attachment(x) for x in case.measurement_positions()])
    return Structure(beam.M, beam.K, C0, holes, points)
