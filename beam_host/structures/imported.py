"""Structures the host did not build, in modal coordinates: a modal model, or FE
matrices reduced.

:func:`modal_model` gives the model of a :class:`beam_host.case.imported.StructureSpec`
(the [structure] table's files, read and checked by the case), cached per spec:

- modal (and the FE files' modes, :mod:`beam_host.case.fe_files`): q the modal
  coordinates, M = I, K = diag(omega_k^2),
  C0 = diag(2 zeta_k omega_k), and the attachment vector of a location its
  row of mass-normalised shapes (phi_k at that location);
- matrices: the reduction of :mod:`beam_host.structures.reduction` (modes below
  2 fmax and a static correction; an MAPDL .full's M and K alike), C0 = T^T C T
  from the damping matrix, or
  Rayleigh from [damping] as for the beam; a location's attachment vector is
  the row of T at its DOF.

Both give the same small dense :class:`beam_host.structures.structure.Structure` the
rest of the host works on; the loaded structure adds m_j p_j p_j^T at each
hole (the drilled material is already in the imported model).
"""

from __future__ import annotations

import functools
import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from beam_host.case.imported import FILE_KINDS, StructureSpec, fingerprint as _fingerprint, \
    read_locations as _read_locations, read_matrix as _read_matrix, read_shapes as _read_shapes
from beam_host.structures.reduction import REDUCTION_TOL, reduce

__all__ = ["modal_model", "ModalModel"]


@dataclass
class ModalModel:
    """M = I (r, r); ``omega2`` (r,); ``C0`` (r, r) or None (Rayleigh from the case);
    ``locations`` name -> attachment vector (r,)."""

    omega2: np.ndarray
    C0: np.ndarray | None
    locations: dict


# ---------------------------------------------------------------------------
# The model in modal coordinates
# ---------------------------------------------------------------------------

@functools.lru_cache(maxsize=4)
def modal_model(spec: StructureSpec) -> ModalModel:
    """The spec's model in modal (or reduced) coordinates (module docstring)."""
    if spec.kind == "modal" or spec.kind in FILE_KINDS:
        if spec.kind == "modal":
            names, shapes = _read_shapes(spec.file("shapes"), len(spec.frequencies),
                                         _fingerprint([spec.file("shapes")]))
            locations = dict(zip(names, shapes))
        else:
            modes = spec.file_modes()
            if modes.warning:
                warnings.warn(modes.warning)
            locations = {n: v.copy() for n, v in modes.shapes.items()}
        w = 2 * math.pi * np.asarray(spec.frequencies)
        C0 = None if spec.damping_ratios is None else \
            np.diag(2 * np.asarray(spec.damping_ratios) * w)
        return ModalModel(w * w, C0, locations)
    if spec.file("full"):
        M, K, _ = spec.full_matrices()
        names, dofs = spec.location_names, spec.full_dofs()
    else:
        M = _read_matrix(spec.file("mass"), _fingerprint([spec.file("mass")]))
        K = _read_matrix(spec.file("stiffness"), _fingerprint([spec.file("stiffness")]))
        names, dofs = _read_locations(spec.file("locations"), K.shape[0],
                                      _fingerprint([spec.file("locations")]))
    red = reduce(K, M, dofs, spec.fmax)
    if red.change >= REDUCTION_TOL and red.basis.shape[1] < K.shape[0]:
        settled = "no second block to compare" if math.isinf(red.change) else \
            f"the last one changed the receptance by {red.change:.2g}"
        warnings.warn(f"{Path(spec.file('stiffness')).name}: the reduction to "
                      f"{red.basis.shape[1]} DOFs did not settle within {red.blocks} static-"
                      f"correction blocks ({settled}; allowed {REDUCTION_TOL:g}): results "
                      f"below {spec.fmax:g} Hz may be less accurate")
    T = red.basis
    C0 = None
    if spec.file("damping"):
        C = _read_matrix(spec.file("damping"), _fingerprint([spec.file("damping")]))
        C0 = T.T @ (C @ T)
        C0 = 0.5 * (C0 + C0.T)
    return ModalModel(red.omega2, C0, {n: T[d].copy() for n, d in zip(names, dofs)})
