"""The host structure of one configuration: matrices and attachment vectors.

A :class:`Structure` is what the co-simulation master, harmonic balance and
the experiments work on: the mass, stiffness and structural damping
matrices (M, K, C0) in the structure's coordinates, and one attachment
vector per hole and per measurement point. An attachment vector p reads a
velocity at its location (p . v) and applies a point force there (F p): one
vector both ways, so the power the structure and a damper exchange is the
same number on both sides.

:func:`assemble` builds it for the built-in beam (``beam_host.structures.beam``): the
loaded configuration carries the masses that the dampers report as rigidly
attached (``particle_mass`` of each hole).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from beam_host.structures.beam import build_beam, rayleigh_coefficients, structural_damping
from beam_host.case import POINT_NAMES, Case
from beam_host.errors import CaseError
from beam_host.structures.imported import modal_model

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
    locations: dict = field(default_factory=dict)

    @property
    def ndof(self) -> int:
        return self.K.shape[0]

    def force_vector(self, point) -> np.ndarray:
        """Unit point force at measurement point ``point`` (1-based index, or its
        name), or at any named location of an imported structure."""
        if isinstance(point, str):
            if point in self.point_names:
                return self.points[:, self.point_names.index(point)].copy()
            return np.array(self.locations[point], dtype=float)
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

    Parameters
    ----------
    case : Case
        The structure and its holes.
    configuration : str
        "bare" (no holes), "empty" (holes, no powder) or "loaded".
    masses : array (holes,), optional
        Rigid masses at the holes [kg] (loaded only; default none).
    """
    if configuration not in CONFIGURATIONS:
        raise ValueError(f"configuration {configuration!r}: one of {', '.join(CONFIGURATIONS)}")
    if case.imported:
        return _assemble_imported(case, configuration, masses)
    empty = build_beam(case, "empty")
    beam = build_beam(case, configuration, masses)
    C0 = structural_damping(case, empty)
    holes = np.column_stack([beam.attachment(h.position) for h in case.holes]) \
        if case.holes else np.zeros((beam.ndof, 0))
    points = np.column_stack([beam.attachment(x) for x in case.measurement_positions()])
    return Structure(beam.M, beam.K, C0, holes, points)


def _assemble_imported(case: Case, configuration: str, masses) -> Structure:
    """An imported structure in modal coordinates (:mod:`beam_host.structures.imported`):
    M = I (+ sum m_j p_j p_j^T loaded), K = diag(omega^2); "bare" is "empty" (the
    drilled material is in the imported model). C0: the model's own (damping
    ratios, a damping matrix), else zeta at every mode (modal) or Rayleigh from
    [damping] at its two modes (matrices)."""
    model = modal_model(case.structure)
    w2 = model.omega2
    M, K = np.eye(len(w2)), np.diag(w2)
    if model.C0 is not None:
        C0 = model.C0.copy()
    elif case.structure.kind != "matrices":      # modal, or an FE file's modes
        C0 = np.diag(2 * case.zeta * np.sqrt(w2))
    else:
        f = np.sort(np.sqrt(np.maximum(w2, 0))) / (2 * math.pi)
        i, j = case.damping_modes
        if max(i, j) > len(f):
            raise CaseError("damping.modes", list(case.damping_modes),
                            f"modes of the reduced model, 1..{len(f)}")
        a, b = rayleigh_coefficients(f[i - 1], f[j - 1], case.zeta)
        C0 = a * M + b * K
    holes = np.column_stack([model.locations[h.location] for h in case.holes]) \
        if case.holes else np.zeros((len(w2), 0))
    points = np.column_stack([model.locations[n] for n in case.point_names])
    if configuration == "loaded":
        if masses is None or len(masses) != len(case.holes):
            raise ValueError("loaded structure: one particle mass per hole is needed")
        M = M + (holes * np.asarray(masses, dtype=float)) @ holes.T
    return Structure(M, K, C0, holes, points, tuple(case.point_names), dict(model.locations))
